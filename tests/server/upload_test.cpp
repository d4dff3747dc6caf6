// POST /api/avatars (issue 16) against a real embody-server: each accepted kind (GLB, VRM, a .gltf
// with its buffers embedded) is listed, served and worn by a user another user sees; each refusal
// has its status, a stable code and a message naming the problem; hostile uploads (a slow body,
// a declared size past the limit, the fuzzers' kind of broken file) leave a room served; uploads
// survive a restart; tokens; eviction past --max-uploads.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>

#include <embody/protocol/pose_frame.hpp>
#include <embody/protocol/snapshot_frame.hpp>
#include "session/jwt.hpp"
#include "client_helpers.hpp"
#include "upload_helpers.hpp"
#include "server_process.hpp"
#include "test_messages.hpp"
#include "ws_test_client.hpp"

namespace embody::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
namespace fs = std::filesystem;

// A user wearing `avatar` in `room` is seen by a second user: its entry arrives in B's snapshots.
void worn_and_seen(uint16_t port, const std::string& avatar, const std::string& room) {
  WsClient a, b;
  a.connect(port);
  a.send_text(hello_wearing("wearer", room, avatar));
  auto w = a.read_type("welcome", 5s);
  ASSERT_TRUE(w) << "no welcome wearing " << avatar;
  const uint32_t a_id = json::parse(*w)["id"];
  join(b, port, "viewer", room);
  a.send_binary(protocol::encode_pose(standing_pose(1)));
  EXPECT_TRUE(sees_with_bones(b, a_id, 5s)) << "B never saw the user wearing " << avatar;
}

class UploadTest : public ::testing::Test {
 protected:
  fs::path corpus() {
    auto c = corpus_dir();
    if (!c) return {};
    return *c / "avatars";
  }
};

TEST_F(UploadTest, GlbVrmAndEmbeddedGltfAreListedServedAndWorn) {
  if (corpus().empty()) GTEST_SKIP() << corpus_missing_message();
  ServerProcess server;
  const uint16_t port = server.port();
  const std::string glb = read_bytes(corpus() / "kaykit_knight.glb");
  HttpResult r = upload(port, glb, "model/gltf-binary", "?name=My%20knight");
  ASSERT_EQ(r.status, 201) << r.body;
  const json entry = json::parse(r.body);
  const std::string id = entry["id"];
  EXPECT_EQ(id.size(), 24u);
  EXPECT_EQ(entry["name"], "My knight");
  EXPECT_TRUE(entry["bones"].contains("hips"));
  EXPECT_TRUE(entry["report"]["confidence"].contains("leftHand"));
  EXPECT_TRUE(entry["report"].contains("warnings"));
  // The same bytes again are the same avatar.
  HttpResult again = upload(port, glb);
  EXPECT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(json::parse(again.body)["id"], id);
  // One entry, as a page asks for an avatar it does not know.
  HttpResult one = http_get(port, "/api/avatars/" + entry["id"].get<std::string>());
  EXPECT_EQ(one.status, 200);
  EXPECT_EQ(json::parse(one.body)["bones"], entry["bones"]);
  EXPECT_EQ(code_of(http_get(port, "/api/avatars/no-such-avatar")), "unknown_avatar");
  // Served as uploaded, listed in the catalog.
  HttpResult file = http_get(port, entry["url"].get<std::string>());
  EXPECT_EQ(file.status, 200);
  EXPECT_EQ(file.body, glb);
  // Over Beast's default body limit (1 MiB), sent as curl sends it (Expect: 100-continue): the
  // header alone once refused it with an empty reply.
  HttpPost big{"/api/avatars", "model/gltf-binary", read_bytes(corpus() / "mixamo_base_godotdemo.glb"), {{"Expect", "100-continue"}}};
  ASSERT_GT(big.body.size(), 1u << 21);
  HttpResult big_reply = http_post(port, big);
  EXPECT_EQ(big_reply.status, 201) << big_reply.body;
  // A VRM (as bytes of unknown type) and a .gltf with its buffers inside.
  HttpResult vrm = upload(port, read_bytes(corpus() / "godette.vrm"), "application/octet-stream");
  ASSERT_EQ(vrm.status, 201) << vrm.body;
  const std::string vrm_id = json::parse(vrm.body)["id"];
  HttpResult gltf = upload(port, embedded_gltf(corpus() / "Superhero_Male_FullBody.gltf"), "model/gltf+json");
  ASSERT_EQ(gltf.status, 201) << gltf.body;
  const json gltf_entry = json::parse(gltf.body);
  EXPECT_EQ(http_get(port, gltf_entry["url"].get<std::string>()).status, 200);
  const json catalog = json::parse(http_get(port, "/api/avatars").body);
  std::set<std::string> ids;
  for (const auto& a : catalog) ids.insert(a["id"].get<std::string>());
  EXPECT_TRUE(ids.count(id) && ids.count(vrm_id) && ids.count(gltf_entry["id"].get<std::string>()));
  EXPECT_TRUE(ids.count("embody_mixamo_t")) << "the bundled avatars stay";
  EXPECT_EQ(metric(port, "embody_avatars_uploaded_total"), 4.0);
  worn_and_seen(port, id, "upload-room");
}

TEST_F(UploadTest, EachRefusalHasItsStatusCodeAndMessage) {
  if (corpus().empty()) GTEST_SKIP() << corpus_missing_message();
  ServerProcess server({"--max-avatar-bytes", "1000000", "--uploads-per-minute", "100"});
  const uint16_t port = server.port();
  HttpResult r = upload(port, "hello", "text/plain");
  EXPECT_EQ(r.status, 415);
  EXPECT_EQ(code_of(r), "unsupported_type");
  EXPECT_NE(r.body.find("text/plain"), std::string::npos) << r.body;
  // Declared over the limit: refused from the header alone.
  r = upload(port, std::string(1000001, 'x'));
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(code_of(r), "too_large");
  EXPECT_NE(r.body.find("1000001"), std::string::npos) << r.body;
  // Chunked, with no declared size: refused as the body passes the limit.
  HttpPost chunked{"/api/avatars", "model/gltf-binary", std::string(3000000, 'x'), {}};
  chunked.chunked = true;
  r = http_post(port, chunked);
  EXPECT_EQ(r.status, 413);
  EXPECT_EQ(code_of(r), "too_large");
  // Not a humanoid: the classifier's reason.
  r = upload(port, read_bytes(corpus() / "khr_fox_negative_bevy.glb"));
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(code_of(r), "not_humanoid");
  EXPECT_NE(r.body.find("not a humanoid"), std::string::npos) << r.body;
  // Broken: the loader's message.
  r = upload(port, std::string("glTF\x02\0\0\0\x30\0\0\0garbage-after-the-header", 36));
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(code_of(r), "bad_model");
  r = upload(port, "not a model at all", "application/octet-stream");
  EXPECT_EQ(code_of(r), "bad_model");
  EXPECT_NE(r.body.find("not a glTF"), std::string::npos) << r.body;
  // A .gltf that names a file beside it: uploads carry their buffers inside.
  r = upload(port, read_bytes(corpus() / "Superhero_Male_FullBody.gltf"), "model/gltf+json");
  EXPECT_EQ(r.status, 422);
  EXPECT_EQ(code_of(r), "bad_model") << r.body;
  EXPECT_EQ(metric(port, "embody_avatars_uploaded_total"), 0.0);
  std::istringstream lines(http_get(port, "/metrics").body);
  std::set<std::string> reasons;
  for (std::string line; std::getline(lines, line);)
    if (line.rfind("embody_avatars_refused_total{reason=\"", 0) == 0) reasons.insert(line.substr(37, line.find('"', 37) - 37));
  EXPECT_EQ(reasons, (std::set<std::string>{"bad_model", "not_humanoid", "too_large", "unsupported_type"}));
}

// A body refused before it is read (declared too large, or past the limit as it streams): the
// sender gets its 413 and may finish sending without its connection being reset. Before: the
// server closed with the body unread, and the kernel answered the bytes still arriving with a
// reset: the sender's write failed ("Broken pipe", "Connection reset by peer"). A browser that
// sees the reset while uploading reports a network error, not the 413 (and some systems drop the
// unread answer on a reset); this test client reads the answer anyway, as curl does.
TEST_F(UploadTest, ARefusedBodyStillGetsItsAnswer) {
  ServerProcess server({"--max-avatar-bytes", "1000000", "--uploads-per-minute", "1000"});
  const std::string big(16u << 20, 'x');
  int answered = 0, tries = 0;
  for (bool chunked : {false, true})
    for (int i = 0; i < 8; ++i, ++tries) {
      HttpPost post{"/api/avatars", "model/gltf-binary", big, {}};
      post.chunked = chunked;
      try {
        HttpResult r = http_post(server.port(), post);
        answered += r.status == 413 && code_of(r) == "too_large";
        if (!chunked) {
          EXPECT_EQ(r.send_error, "") << "declared upload " << i << ": the body was cut off";
        }
      } catch (const std::exception& e) {
        ADD_FAILURE() << (chunked ? "chunked" : "declared") << " upload " << i << ": no answer: " << e.what();
      }
    }
  EXPECT_EQ(answered, tries);
  // The connections were closed after the drain, not left open: the server still takes more.
  EXPECT_EQ(http_get(server.port(), "/healthz").status, 200);
}

TEST_F(UploadTest, TooManyUploadsFromOneAddressAre429) {
  ServerProcess server({"--uploads-per-minute", "2"});
  const uint16_t port = server.port();
  EXPECT_EQ(upload(port, "x").status, 422);
  EXPECT_EQ(upload(port, "x").status, 422);
  HttpResult r = upload(port, "x");
  EXPECT_EQ(r.status, 429);
  EXPECT_EQ(code_of(r), "too_many_uploads");
}

TEST_F(UploadTest, UploadsSurviveARestart) {
  if (corpus().empty()) GTEST_SKIP() << corpus_missing_message();
  const fs::path data = fs::temp_directory_path() / ("embody_upload_data_" + std::to_string(getpid()));
  fs::remove_all(data);
  std::string id;
  {
    ServerProcess server({"--data", data.string()});
    HttpResult r = upload(server.port(), read_bytes(corpus() / "kaykit_knight.glb"), "model/gltf-binary", "?name=Kept");
    ASSERT_EQ(r.status, 201) << r.body;
    id = json::parse(r.body)["id"];
  }
  ServerProcess again({"--data", data.string()});
  const json catalog = json::parse(http_get(again.port(), "/api/avatars").body);
  bool listed = false;
  for (const auto& a : catalog) listed = listed || (a["id"] == id && a["name"] == "Kept");
  EXPECT_TRUE(listed) << catalog.dump();
  worn_and_seen(again.port(), id, "after-restart");
  fs::remove_all(data);
}

TEST_F(UploadTest, WithASecretUploadingNeedsATokenThatAllowsIt) {
  ServerProcess server({"--auth-secret", "s3cret"});
  const uint16_t port = server.port();
  EXPECT_EQ(code_of(upload(port, "x")), "unauthorized");
  const std::string no_upload = server::sign_token(R"({"sub":"ann","rooms":["*"],"exp":4102444800})", "s3cret");
  HttpPost p{"/api/avatars", "model/gltf-binary", "x", {{"Authorization", "Bearer " + no_upload}}};
  HttpResult r = http_post(port, p);
  EXPECT_EQ(r.status, 403);
  EXPECT_EQ(code_of(r), "forbidden");
  p.headers = {{"Authorization", "Bearer " + server::sign_token(R"({"sub":"ann","rooms":["*"],"exp":4102444800,"upload":true})", "s3cret")}};
  r = http_post(port, p);
  EXPECT_EQ(code_of(r), "bad_model") << "allowed, then refused for what it is";
  p.headers = {{"Authorization", "Bearer " + server::sign_token(R"({"sub":"ann","rooms":["*"],"exp":4102444800,"upload":true})", "other")}};
  EXPECT_EQ(http_post(port, p).status, 401);
}

TEST_F(UploadTest, PastMaxUploadsTheOldestNoOneWearsGoes) {
  if (corpus().empty()) GTEST_SKIP() << corpus_missing_message();
  ServerProcess server({"--max-uploads", "1"});
  const uint16_t port = server.port();
  auto listed = [&](const std::string& id) {
    for (const auto& a : json::parse(http_get(port, "/api/avatars").body))
      if (a["id"] == id) return true;
    return false;
  };
  const std::string first = json::parse(upload(port, read_bytes(corpus() / "kaykit_knight.glb")).body)["id"];
  // Worn: kept, one over the bound.
  WsClient wearer;
  wearer.connect(port);
  wearer.send_text(hello_wearing("w", "evict-room", first));
  ASSERT_TRUE(wearer.read_type("welcome", 5s));
  HttpResult second = upload(port, read_bytes(corpus() / "godette.vrm"));
  ASSERT_EQ(second.status, 201) << second.body;
  const std::string second_id = json::parse(second.body)["id"];
  EXPECT_TRUE(listed(first));
  // No longer worn: the next upload evicts the oldest.
  wearer.close();
  ASSERT_TRUE(eventually([&] { return metric(port, "embody_users") == 0.0; }, 5s));
  HttpResult third = upload(port, read_bytes(corpus() / "q_platformer_character.glb"));
  ASSERT_EQ(third.status, 201) << third.body;
  EXPECT_FALSE(listed(first));
  EXPECT_EQ(http_get(port, "/avatars/" + first).status, 404);
  EXPECT_TRUE(listed(json::parse(third.body)["id"]));
}

// While a room is served: a body that trickles, bodies declared huge, broken files. The room's
// user keeps getting snapshots at the tick rate and another upload goes through meanwhile.
TEST_F(UploadTest, HostileUploadsLeaveEveryoneElseServed) {
  if (corpus().empty()) GTEST_SKIP() << corpus_missing_message();
  ServerProcess server({"--uploads-per-minute", "1000"});
  const uint16_t port = server.port();
  WsClient user;
  join(user, port, "player", "busy-room");
  user.send_binary(protocol::encode_pose(standing_pose(1)));

  namespace net = boost::asio;
  net::io_context ioc;
  net::ip::tcp::socket slow(ioc);
  slow.connect({net::ip::make_address("127.0.0.1"), port});
  net::write(slow, net::buffer(std::string("POST /api/avatars HTTP/1.1\r\nHost: x\r\nContent-Type: model/gltf-binary\r\n"
                                           "Content-Length: 500000\r\n\r\nglTF")));
  // Broken files of the kinds the glTF fuzzer feeds the loader: a real GLB cut short, its JSON
  // chunk scrambled, its length fields lying, random bytes behind the magic.
  const std::string knight = read_bytes(corpus() / "kaykit_knight.glb");
  std::vector<std::string> broken = {knight.substr(0, knight.size() * 3 / 5), knight.substr(0, 40)};
  std::string scrambled = knight;
  for (size_t i = 20; i < 2000 && i < scrambled.size(); i += 7) scrambled[i] = static_cast<char>(scrambled[i] ^ 0x5a);
  broken.push_back(scrambled);
  std::string lying = knight;
  lying[12] = '\xff', lying[13] = '\xff', lying[14] = '\xff';  // the JSON chunk's length
  broken.push_back(lying);
  broken.push_back(std::string("glTF") + std::string(4000, '\x7f'));
  std::atomic<bool> stop{false};
  std::atomic<int> refused_broken{0};
  std::thread hostile([&] {
    size_t next = 0;
    while (!stop) {
      boost::system::error_code ec;
      net::write(slow, net::buffer("\0", 1), ec);  // one byte every 20 ms
      HttpResult r = upload(port, broken[next++ % broken.size()]);
      if (r.status == 422) ++refused_broken;
      http_post(port, {"/api/avatars", "model/gltf-binary", std::string(2000, 'g'), {}});
      std::this_thread::sleep_for(20ms);
    }
  });
  const auto start = std::chrono::steady_clock::now();
  int snapshots = 0;
  while (std::chrono::steady_clock::now() - start < 1500ms) {
    if (auto m = user.read(500ms); m && m->binary) ++snapshots;
  }
  const HttpResult meanwhile = upload(port, read_bytes(corpus() / "kaykit_knight.glb"));
  stop = true;
  hostile.join();
  std::printf("snapshots in 1.5 s of hostile uploads: %d; broken files refused: %d\n", snapshots, refused_broken.load());
  EXPECT_GT(snapshots, 72) << "72 Hz for 1.5 s is 108 snapshots";
  EXPECT_GE(refused_broken.load(), 5) << "each broken file is refused as such (422)";
  EXPECT_EQ(meanwhile.status, 201) << meanwhile.body;
  EXPECT_FALSE(user.closed());
}

}  // namespace
}  // namespace embody::test
