#include "metrics_scrape.hpp"

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <sstream>

namespace embody::sim {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
using tcp = net::ip::tcp;

std::optional<MetricValues> scrape_metrics(const WsUrl& server, std::string& error) {
  try {
    net::io_context ioc;
    tcp::resolver resolver(ioc);
    beast::tcp_stream stream(ioc);
    stream.expires_after(std::chrono::seconds(5));
    stream.connect(resolver.resolve(server.host, std::to_string(server.port)));
    http::request<http::empty_body> req{http::verb::get, "/metrics", 11};
    req.set(http::field::host, server.host);
    http::write(stream, req);
    beast::flat_buffer buffer;
    http::response_parser<http::string_body> parser;
    parser.body_limit(8 << 20);
    http::read(stream, buffer, parser);
    auto res = parser.release();
    beast::error_code ignored;
    stream.socket().shutdown(tcp::socket::shutdown_both, ignored);
    if (res.result_int() != 200) {
      error = "/metrics answered " + std::to_string(res.result_int());
      return std::nullopt;
    }
    return parse_metrics(res.body());
  } catch (const std::exception& e) {
    error = std::string("/metrics: ") + e.what();
    return std::nullopt;
  }
}

MetricValues parse_metrics(const std::string& text) {
  MetricValues out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    // The value follows the last space outside the labels.
    const size_t brace = line.rfind('}');
    const size_t space = line.find(' ', brace == std::string::npos ? 0 : brace);
    if (space == std::string::npos) continue;
    char* end = nullptr;
    const std::string value = line.substr(space + 1);
    const double v = std::strtod(value.c_str(), &end);
    if (end == value.c_str()) continue;
    out[line.substr(0, space)] = v;
  }
  return out;
}

double metric(const MetricValues& m, const std::string& name, double fallback) {
  auto it = m.find(name);
  return it == m.end() ? fallback : it->second;
}

double metric_sum(const MetricValues& m, const std::string& name) {
  double sum = 0;
  for (auto it = m.lower_bound(name + "{"); it != m.end() && it->first.rfind(name + "{", 0) == 0; ++it)
    sum += it->second;
  return sum;
}

}  // namespace embody::sim
