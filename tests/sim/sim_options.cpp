#include "sim_options.hpp"

#include <charconv>
#include <cmath>

namespace embody::sim {

std::string WsUrl::text() const {
  const bool v6 = host.find(':') != std::string::npos;
  return "ws://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(port) + target;
}

std::optional<WsUrl> parse_ws_url(const std::string& url, std::string& error) {
  const std::string scheme = "ws://";
  if (url.rfind(scheme, 0) != 0) {
    error = "url '" + url + "': only ws:// URLs are supported";
    return std::nullopt;
  }
  std::string rest = url.substr(scheme.size());
  WsUrl out;
  const size_t slash = rest.find('/');
  std::string authority = rest.substr(0, slash);
  out.target = slash == std::string::npos ? "/" : rest.substr(slash);
  std::string port_text;
  if (!authority.empty() && authority[0] == '[') {
    const size_t close = authority.find(']');
    if (close == std::string::npos) {
      error = "url '" + url + "': unterminated [ipv6]";
      return std::nullopt;
    }
    out.host = authority.substr(1, close - 1);
    if (close + 1 < authority.size() && authority[close + 1] == ':') port_text = authority.substr(close + 2);
  } else {
    const size_t colon = authority.rfind(':');
    out.host = authority.substr(0, colon);
    if (colon != std::string::npos) port_text = authority.substr(colon + 1);
  }
  if (out.host != "127.0.0.1" && out.host != "localhost" && out.host != "::1") {
    error = "url '" + url + "': host '" + out.host + "' is not loopback (127.0.0.1, localhost, ::1)";
    return std::nullopt;
  }
  unsigned port = 0;
  auto [end, ec] = std::from_chars(port_text.data(), port_text.data() + port_text.size(), port);
  if (port_text.empty() || ec != std::errc() || end != port_text.data() + port_text.size() || port == 0 ||
      port > 65535) {
    error = "url '" + url + "': needs a port 1..65535";
    return std::nullopt;
  }
  out.port = static_cast<uint16_t>(port);
  return out;
}

std::string usage() {
  return "usage: embody-sim --url ws://127.0.0.1:PORT/ws --users N --rooms R --rate HZ --duration S\n"
         "                  [--ramp S] [--settle S] [--motion synthetic|FILE.bvh ...] [--avatar ID]\n"
         "                  [--json FILE] [--threads 1|2] [--room-prefix P] [--echo] [--quiet] [--hands]\n"
         "                  [--talkers FRACTION]\n"
         "\n"
         "Simulated users speaking protocol v1 to an embody-server on this machine. Users connect\n"
         "over --ramp seconds, settle for --settle, then --duration seconds are measured; each sends\n"
         "pose frames at --rate and reads every snapshot. --motion takes one or more sources that\n"
         "the users cycle through (each user at its own offset in the clip). --echo drives the\n"
         "load floor (tests/load/echo_floor): no hello, every binary reply counts as a snapshot.\n"
         "--hands: the users ask for the \"hands\" extension (extended snapshots) and send pose frames\n"
         "with a hands block (128 bytes) whose finger curls move.\n"
         "--talkers F: every user asks for \"voice\" and a share F (0..1) of them talks: a 60-byte\n"
         "voice frame (an Opus packet at 24 kb/s) every 20 ms; the report counts the voice heard.\n"
         "Limits: at most 10000 users, 240 Hz, 3600 s; loopback URLs only.\n"
         "Chaos mode (issue 13): embody-sim --chaos SECONDS --url ... (embody-sim --chaos --help).\n";
}

namespace {

bool to_double(const std::string& s, double& out) {
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return !s.empty() && end == s.c_str() + s.size() && std::isfinite(out);
}

bool to_size(const std::string& s, size_t& out) {
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return !s.empty() && ec == std::errc() && end == s.data() + s.size();
}

ParsedOptions fail(std::string message) {
  ParsedOptions p;
  p.exit_code = 2;
  p.message = std::move(message) + "\n" + usage();
  return p;
}

}  // namespace

ParsedOptions parse_options(const std::vector<std::string>& args) {
  SimOptions o;
  bool have_url = false;
  bool motions_given = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      ParsedOptions p;
      p.message = usage();
      return p;
    } else if (a == "--echo") {
      o.mode = SimMode::echo;
    } else if (a == "--quiet") {
      o.quiet = true;
    } else if (a == "--hands") {
      o.hands = true;
    } else if (a == "--talkers") {
      if (!value(v) || !to_double(v, o.talkers) || o.talkers < 0 || o.talkers > 1)
        return fail("--talkers: a fraction of the users in [0, 1]");
    } else if (a == "--url") {
      if (!value(v)) return fail("--url needs a value");
      std::string error;
      auto url = parse_ws_url(v, error);
      if (!url) return fail(error);
      o.url = *url;
      have_url = true;
    } else if (a == "--users") {
      if (!value(v) || !to_size(v, o.users) || o.users < 1 || o.users > kMaxUsers)
        return fail("--users: a count 1.." + std::to_string(kMaxUsers));
    } else if (a == "--rooms") {
      if (!value(v) || !to_size(v, o.rooms) || o.rooms < 1) return fail("--rooms: a count >= 1");
    } else if (a == "--rate") {
      if (!value(v) || !to_double(v, o.rate) || o.rate <= 0 || o.rate > kMaxRate)
        return fail("--rate: Hz in (0, 240]");
    } else if (a == "--duration") {
      if (!value(v) || !to_double(v, o.duration) || o.duration <= 0 || o.duration > kMaxDuration)
        return fail("--duration: seconds in (0, 3600]");
    } else if (a == "--ramp") {
      if (!value(v) || !to_double(v, o.ramp) || o.ramp < 0 || o.ramp > 600) return fail("--ramp: seconds in [0, 600]");
    } else if (a == "--settle") {
      if (!value(v) || !to_double(v, o.settle) || o.settle < 0 || o.settle > 600)
        return fail("--settle: seconds in [0, 600]");
    } else if (a == "--motion") {
      if (!motions_given) o.motions.clear();
      motions_given = true;
      // One or more sources: every following argument up to the next flag.
      while (i + 1 < args.size() && args[i + 1].rfind("--", 0) != 0) o.motions.push_back(args[++i]);
      if (o.motions.empty()) return fail("--motion: synthetic or one or more .bvh files");
    } else if (a == "--avatar") {
      if (!value(o.avatar)) return fail("--avatar needs a value");
    } else if (a == "--json") {
      if (!value(o.json_path)) return fail("--json needs a file name");
    } else if (a == "--room-prefix") {
      if (!value(o.room_prefix) || o.room_prefix.empty()) return fail("--room-prefix needs a value");
    } else if (a == "--threads") {
      size_t t = 0;
      if (!value(v) || !to_size(v, t) || t < 1 || t > 2) return fail("--threads: 1 or 2");
      o.threads = static_cast<unsigned>(t);
    } else {
      return fail("unknown argument '" + a + "'");
    }
  }
  if (!have_url) return fail("--url is required");
  if (o.rooms > o.users) return fail("--rooms: more rooms than users");
  ParsedOptions p;
  p.options = o;
  return p;
}

bool is_talker(size_t index, double fraction) {
  const double i = static_cast<double>(index);
  return std::floor((i + 1) * fraction) > std::floor(i * fraction);
}

}  // namespace embody::sim
