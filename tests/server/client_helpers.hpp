// Helpers the fault and reliability tests share: a join that waits for the welcome, a /metrics
// reader, polling for a condition or a gauge, the next message of some types, and a raw
// WebSocket client that never reads (a slow consumer the server cannot drain).
#pragma once

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <atomic>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {

// Connects, says hello for `room` and waits for the welcome; returns the user's id. Throws when
// no welcome comes within 5 s.
inline uint32_t join(WsClient& c, uint16_t port, const std::string& name, const std::string& room) {
  c.connect(port);
  c.send_text(hello(name, room));
  auto w = c.read_type("welcome", std::chrono::seconds(5));
  if (!w) throw std::runtime_error("no welcome for " + name);
  return nlohmann::json::parse(*w)["id"];
}

// Connects, says hello_with `features` (null: none) and `token` (empty: none), and returns the
// welcome. Throws when none comes within 5 s.
inline nlohmann::json join_with(WsClient& c, uint16_t port, const std::string& name, const std::string& room,
                                const nlohmann::json& features, const std::string& token = "") {
  c.connect(port);
  c.send_text(hello_with(name, room, features, token));
  auto w = c.read_type("welcome", std::chrono::seconds(5));
  if (!w) throw std::runtime_error("no welcome for " + name);
  return nlohmann::json::parse(*w);
}

// A value of /metrics (first sample of that name), or NaN.
inline double metric(uint16_t port, const std::string& name) {
  std::istringstream in(http_get(port, "/metrics").body);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(name + " ", 0) == 0 || line.rfind(name + "{", 0) == 0) return std::stod(line.substr(line.rfind(' ') + 1));
  return std::nan("");
}

// Polls `done` every 50 ms until it holds or `within` passes; returns its last value.
inline bool eventually(const std::function<bool()>& done, std::chrono::milliseconds within) {
  const auto deadline = std::chrono::steady_clock::now() + within;
  while (true) {
    if (done()) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// `threads` x `tries` clients, each connecting, saying hello for `room` and closing its socket at
// once without a close frame (the race of issue 13's ghost members). Returns how many connected.
inline int hello_then_drop(uint16_t port, const std::string& room, int threads, int tries) {
  std::atomic<int> done{0};
  std::vector<std::thread> workers;
  for (int t = 0; t < threads; ++t)
    workers.emplace_back([&] {
      for (int i = 0; i < tries; ++i) {
        try {
          WsClient c;
          c.connect(port);
          c.send_text(hello("ghost", room));
          c.drop_without_close();
          ++done;
        } catch (const std::exception&) {
        }
      }
    });
  for (auto& w : workers) w.join();
  return done.load();
}

// The /metrics gauge `name` once it equals `want` (polled for `within`), or its last value (NaN
// while the server does not answer).
inline double gauge_settles(uint16_t port, const std::string& name, double want, std::chrono::milliseconds within) {
  double v = std::nan("");
  eventually(
      [&] {
        try {
          v = metric(port, name);
        } catch (const std::exception&) {
          v = std::nan("");
          return false;
        }
        return v == want;
      },
      within);
  return v;
}

// The next text message of `c` whose type is one of `types` (snapshots and others skipped), as
// JSON; null when none comes within `within` or the connection closes first.
inline nlohmann::json next_of(WsClient& c, const std::set<std::string>& types,
                              std::chrono::milliseconds within = std::chrono::seconds(5)) {
  auto m = c.read_until(
      [&](const WsMessage& m) {
        if (m.binary) return false;
        auto j = nlohmann::json::parse(m.data, nullptr, false);
        return j.is_object() && types.count(j.value("type", ""));
      },
      within);
  return m ? nlohmann::json::parse(m->data) : nlohmann::json();
}

// A WebSocket client on a raw socket with a tiny receive buffer: it does the handshake, says
// hello, and from then on never reads, so whatever the server writes backs up at once.
class RawStalledClient {
 public:
  // `hello_text`: its hello (default: a plain one for `room`).
  explicit RawStalledClient(uint16_t port, const std::string& room, const std::string& hello_text = "") {
    fd_ = socket(AF_INET, SOCK_STREAM, 0);
    int small = 4096;
    setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);  // before connect: sets the window
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(port);
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) throw std::runtime_error("connect");
    timeval tv{5, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const std::string req = "GET /ws HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                            "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n";
    write_all(req);
    // Read the 101 response byte by byte so that nothing after it is consumed.
    std::string head;
    char ch;
    while (head.find("\r\n\r\n") == std::string::npos && recv(fd_, &ch, 1, 0) == 1) head += ch;
    if (head.rfind("HTTP/1.1 101", 0) != 0) throw std::runtime_error("no upgrade: " + head);
    send_text(hello_text.empty() ? hello("stalled", room) : hello_text);
  }
  ~RawStalledClient() { close(fd_); }

  void send_text(const std::string& text) {
    std::string frame;
    frame += char(0x81);  // FIN, text
    const uint8_t mask[4] = {0x12, 0x34, 0x56, 0x78};
    if (text.size() < 126) {
      frame += char(0x80 | text.size());
    } else {
      frame += char(0x80 | 126);
      frame += char(text.size() >> 8);
      frame += char(text.size() & 0xff);
    }
    frame.append(reinterpret_cast<const char*>(mask), 4);
    for (size_t i = 0; i < text.size(); ++i) frame += char(text[i] ^ mask[i % 4]);
    write_all(frame);
  }

  // After the fault: whether the server has closed this socket (reads everything left; EOF or
  // a reset ends it). Only a check at the end: the client never reads before.
  bool closed_by_server(std::chrono::seconds within) {
    timeval tv{1, 0};
    setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    const auto end = std::chrono::steady_clock::now() + within;
    char buf[65536];
    while (std::chrono::steady_clock::now() < end) {
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n == 0) return true;
      if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return true;
    }
    return false;
  }

 private:
  void write_all(const std::string& s) {
    size_t off = 0;
    while (off < s.size()) {
      const ssize_t n = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (n <= 0) throw std::runtime_error("send");
      off += static_cast<size_t>(n);
    }
  }
  int fd_ = -1;
};

}  // namespace embody::test
