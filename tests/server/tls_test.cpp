// TLS (issue 9): a real embody-server started with --tls-cert/--tls-key made at test time, real
// https and wss clients that verify that certificate, and plain clients that must be turned away
// without disturbing anyone else.
#include <gtest/gtest.h>

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include <embody/protocol/pose_frame.hpp>
#include "server_process.hpp"
#include "shutdown_expectations.hpp"
#include <embody/protocol/snapshot_frame.hpp>
#include "test_certificate.hpp"
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

std::vector<uint8_t> pose_frame(uint16_t seq) {
  auto bytes = protocol::encode_pose(standing_pose(seq));
  return {bytes.begin(), bytes.end()};
}

// Waits for a snapshot in which user `id` has pose `seq` solved (the server's ack).
bool snapshot_acks(WsClient& c, uint32_t id, uint16_t seq, std::chrono::milliseconds timeout = 3s) {
  return c
      .read_until(
          [&](const WsMessage& m) {
            if (!m.binary) return false;
            auto s = protocol::decode_snapshot(m.bytes());
            if (!s) return false;
            for (const auto& e : s->entries)
              if (e.id == id && e.ack_seq == seq) return true;
            return false;
          },
          timeout)
      .has_value();
}

// A counter or gauge from a /metrics body; -1 when it is not there.
double metric(const std::string& body, const std::string& name) {
  std::istringstream in(body);
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(name + " ", 0) == 0) return std::stod(line.substr(name.size() + 1));
  return -1;
}

std::filesystem::path fresh_dir(const std::string& what) {
  static int counter = 0;
  auto d = std::filesystem::temp_directory_path() /
           ("embody_tls_" + what + "_" + std::to_string(getpid()) + "_" + std::to_string(counter++));
  std::filesystem::create_directories(d);
  return d;
}

class TlsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fresh_dir("suite");
    cert_ = make_test_certificate(dir_);
    server_ = new ServerProcess({"--tls-cert", cert_.cert.string(), "--tls-key", cert_.key.string(),
                                 "--tls-handshake-timeout-ms", "500"});
  }
  static void TearDownTestSuite() {
    delete server_;
    server_ = nullptr;
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  static uint16_t port() { return server_->port(); }
  static std::string ca() { return cert_.cert.string(); }
  static double tls_failures() {
    return metric(https_get(port(), "/metrics", ca()).body, "embody_tls_handshakes_failed_total");
  }

  static inline std::filesystem::path dir_;
  static inline TestCertificate cert_;
  static inline ServerProcess* server_ = nullptr;
};

TEST_F(TlsTest, HttpsServesHealthzStaticFilesAndMetrics) {
  auto health = https_get(port(), "/healthz", ca());
  EXPECT_EQ(health.status, 200);
  EXPECT_EQ(json::parse(health.body)["status"], "ok");

  auto page = https_get(port(), "/", ca());
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.content_type.find("text/html"), std::string::npos) << page.content_type;

  auto metrics = https_get(port(), "/metrics", ca());
  EXPECT_EQ(metric(metrics.body, "embody_tls"), 1.0);
  EXPECT_NE(server_->log().find("listening on https://"), std::string::npos) << server_->log();
}

TEST_F(TlsTest, WssHelloJoinPoseSnapshot) {
  WsClient c;
  c.connect_tls(port(), ca());
  c.send_text(hello("alice", "tls-room"));
  auto w = c.read_type("welcome");
  ASSERT_TRUE(w);
  const uint32_t id = json::parse(*w)["id"];
  c.send_binary(pose_frame(7));
  EXPECT_TRUE(snapshot_acks(c, id, 7));
  c.close();
}

TEST_F(TlsTest, ClientTrustingAnotherCertificateIsRefused) {
  // Without this the passing tests above could mean "no verification at all".
  auto dir = fresh_dir("other");
  auto other = make_test_certificate(dir, "other");
  WsClient c;
  EXPECT_ANY_THROW(c.connect_tls(port(), other.cert.string()));
  EXPECT_ANY_THROW(https_get(port(), "/healthz", other.cert.string()));
  std::filesystem::remove_all(dir);
}

TEST_F(TlsTest, PlainClientsFailCleanlyWhileTheTlsClientGoesOn) {
  WsClient tls_client;
  tls_client.connect_tls(port(), ca());
  tls_client.send_text(hello("bob", "mixed"));
  auto w = tls_client.read_type("welcome");
  ASSERT_TRUE(w);
  const uint32_t id = json::parse(*w)["id"];
  const double failures_before = tls_failures();
  ASSERT_GE(failures_before, 0);

  // Plain ws and plain http on the TLS port: the server reads no request, the client sees the
  // connection end (an exception here, not a hang or a garbage reply).
  WsClient plain;
  EXPECT_ANY_THROW(plain.connect(port()));
  EXPECT_ANY_THROW(http_get(port(), "/healthz"));

  // The TLS client is still served: control messages and snapshots both.
  tls_client.send_text(R"({"type":"ping","t":42})");
  auto pong = tls_client.read_type("pong");
  ASSERT_TRUE(pong);
  EXPECT_EQ(json::parse(*pong)["t"], 42);
  tls_client.send_binary(pose_frame(3));
  EXPECT_TRUE(snapshot_acks(tls_client, id, 3));
  EXPECT_GE(tls_failures(), failures_before + 2);
  tls_client.close();
}

TEST_F(TlsTest, ConnectionThatNeverHandshakesIsDroppedAtTheTimeout) {
  // A TCP connection that says nothing would otherwise hold a socket for ever.
  namespace net = boost::asio;
  net::io_context ioc;
  net::ip::tcp::socket s(ioc);
  s.connect({net::ip::make_address("127.0.0.1"), port()});
  const auto started = std::chrono::steady_clock::now();
  char byte;
  boost::system::error_code result = net::error::would_block;
  net::async_read(s, net::buffer(&byte, 1), [&](boost::system::error_code ec, size_t) { result = ec; });
  ioc.run_for(3s);
  const auto waited = std::chrono::steady_clock::now() - started;
  EXPECT_TRUE(result == net::error::eof || result == net::error::connection_reset) << result.message();
  EXPECT_GE(waited, 400ms);  // the 500 ms timeout closed it, not something sooner
  EXPECT_LT(waited, 2500ms);
}

TEST(TlsShutdownTest, SigtermClosesWssClientsWith1001AndExitsZero) {
  auto dir = fresh_dir("sigterm");
  auto cert = make_test_certificate(dir);
  ServerProcess server({"--tls-cert", cert.cert.string(), "--tls-key", cert.key.string()});
  std::vector<std::unique_ptr<WsClient>> clients;
  for (int i = 0; i < 6; ++i) {
    clients.push_back(std::make_unique<WsClient>());
    clients.back()->connect_tls(server.port(), cert.cert.string());
    clients.back()->send_text(hello("u" + std::to_string(i), "bye"));
    ASSERT_TRUE(clients.back()->read_type("welcome"));
  }
  std::thread killer([&] { EXPECT_EQ(server.terminate(), 0) << server.log(); });
  for (auto& c : clients) expect_shutdown_then_close_1001(*c);
  killer.join();
  std::filesystem::remove_all(dir);
}

TEST(TlsPlainTest, WithoutTlsFlagsTheServerSaysTlsOff) {
  ServerProcess server;
  EXPECT_EQ(metric(http_get(server.port(), "/metrics").body, "embody_tls"), 0.0);
  EXPECT_NE(server.log().find("listening on http://"), std::string::npos) << server.log();
  EXPECT_NE(server.log().find("tls off"), std::string::npos) << server.log();
}

// Sets an environment variable for one scope (the server process inherits it), even when the
// scope ends with an exception.
struct ScopedEnv {
  ScopedEnv(const char* name, const std::string& value) : name(name) { setenv(name, value.c_str(), 1); }
  ~ScopedEnv() { unsetenv(name); }
  const char* name;
};

TEST(TlsSettingsTest, CertificateAndKeyFromTheEnvironmentAndTheConfigFile) {
  // Like every setting: EMBODY_TLS_CERT / EMBODY_TLS_KEY, and tls-cert / tls-key lines.
  auto dir = fresh_dir("settings");
  auto cert = make_test_certificate(dir);
  {
    std::ofstream(dir / "embody.conf") << "# TLS from the file\ntls-cert = " << cert.cert.string() << "\n";
    ScopedEnv key("EMBODY_TLS_KEY", cert.key.string());
    ServerProcess server({"--config", (dir / "embody.conf").string()});
    EXPECT_EQ(https_get(server.port(), "/healthz", cert.cert.string()).status, 200);
  }
  {
    ScopedEnv c("EMBODY_TLS_CERT", cert.cert.string());
    ScopedEnv k("EMBODY_TLS_KEY", cert.key.string());
    ServerProcess server;
    EXPECT_EQ(https_get(server.port(), "/healthz", cert.cert.string()).status, 200);
  }
  std::filesystem::remove_all(dir);
}

// A refused TLS setup: the server exits non-zero before it listens, naming the file at fault.
struct Refusal {
  const char* what;
  std::function<std::vector<std::string>(const TestCertificate& good, const TestCertificate& other,
                                         const std::filesystem::path& dir)>
      args;
  std::function<std::string(const TestCertificate& good, const std::filesystem::path& dir)> named;  // must be in the log
};

TEST(TlsStartTest, BadTlsSettingsStopTheStartNamingTheFile) {
  const std::vector<Refusal> refusals = {
      {"certificate without key",
       [](auto& g, auto&, auto&) { return std::vector<std::string>{"--tls-cert", g.cert.string()}; },
       [](auto& g, auto&) { return g.cert.string(); }},
      {"key without certificate",
       [](auto& g, auto&, auto&) { return std::vector<std::string>{"--tls-key", g.key.string()}; },
       [](auto& g, auto&) { return g.key.string(); }},
      {"missing key file",
       [](auto& g, auto&, auto& d) {
         return std::vector<std::string>{"--tls-cert", g.cert.string(), "--tls-key", (d / "missing.key").string()};
       },
       [](auto&, auto& d) { return (d / "missing.key").string(); }},
      {"certificate that is not PEM",
       [](auto& g, auto&, auto& d) {
         std::ofstream(d / "garbage.crt") << "not a certificate\n";
         return std::vector<std::string>{"--tls-cert", (d / "garbage.crt").string(), "--tls-key", g.key.string()};
       },
       [](auto&, auto& d) { return (d / "garbage.crt").string(); }},
      {"key of another certificate",
       [](auto& g, auto& o, auto&) {
         return std::vector<std::string>{"--tls-cert", g.cert.string(), "--tls-key", o.key.string()};
       },
       [](auto&, auto& d) { return (d / "other.key").string(); }},
  };
  auto dir = fresh_dir("refusals");
  auto good = make_test_certificate(dir, "server");
  auto other = make_test_certificate(dir, "other");
  for (const auto& r : refusals) {
    SCOPED_TRACE(r.what);
    try {
      ServerProcess server(r.args(good, other, dir));
      ADD_FAILURE() << "the server started";
    } catch (const ServerExited& e) {
      EXPECT_NE(e.status, 0);
      EXPECT_NE(e.log.find(r.named(good, dir)), std::string::npos) << e.log;
    }
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace embody::test
