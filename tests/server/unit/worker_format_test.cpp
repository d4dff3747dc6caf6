// The avatar worker's answer as the server reads it (worker/worker_format): a real avatar's answer
// comes back whole, and each way a worker a file has taken over could lie is refused, naming the
// place, before anything is built from it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <embody/avatar/gltf_loader.hpp>
#include <embody/recognize/classifier.hpp>

#include "test_paths.hpp"
#include "worker/worker_format.hpp"

namespace embody::worker {
namespace {

using nlohmann::json;

WorkerAnswer knight_answer() {
  WorkerAnswer a;
  a.outcome = WorkerAnswer::Outcome::loaded;
  a.skeleton = load_skeleton((test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb").string());
  a.humanoid = classify(a.skeleton);
  a.sandbox.seccomp = true;
  return a;
}

// The knight's answer with `change` made to its JSON; what decode_answer says of it.
std::string refusal_after(const std::function<void(json&)>& change) {
  json j = json::parse(encode_answer(knight_answer()));
  change(j);
  std::string error;
  auto decoded = decode_answer(j.dump(), AnswerLimits{}, error);
  return decoded ? "(accepted)" : error;
}

TEST(WorkerFormat, ARealAnswerComesBackWhole) {
  const WorkerAnswer sent = knight_answer();
  std::string error;
  auto got = decode_answer(encode_answer(sent), AnswerLimits{}, error);
  ASSERT_TRUE(got) << error;
  ASSERT_EQ(got->skeleton.nodes.size(), sent.skeleton.nodes.size());
  for (size_t i = 0; i < sent.skeleton.nodes.size(); ++i) {
    const auto& a = sent.skeleton.nodes[i];
    const auto& b = got->skeleton.nodes[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.parent, b.parent);
    EXPECT_EQ(a.children, b.children);
    EXPECT_EQ(a.depth, b.depth);
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) EXPECT_FLOAT_EQ(a.rest_world[c][r], b.rest_world[c][r]) << "node " << i;
  }
  EXPECT_EQ(got->humanoid.nodes, sent.humanoid.nodes);
  EXPECT_EQ(got->humanoid.pose, sent.humanoid.pose);
  EXPECT_EQ(got->humanoid.evidence[0].chose, sent.humanoid.evidence[0].chose);
  EXPECT_FLOAT_EQ(got->skeleton.height, sent.skeleton.height);
  EXPECT_TRUE(got->sandbox.seccomp);
}

TEST(WorkerFormat, LiesAboutTheTreeAreRefused) {
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["nodes"][1]["parent"] = 1; }).find("parent"), std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["nodes"][0]["children"].push_back(100000); }).find("out of range"),
            std::string::npos);
  // A loop of parents that children agree with: 0 -> 1 -> 0.
  EXPECT_NE(refusal_after([](json& j) {
              auto& n = j["skeleton"]["nodes"];
              for (auto& node : n) node["children"] = json::array(), node["parent"] = -1;
              n[0]["parent"] = 1, n[1]["parent"] = 0;
              n[0]["children"] = {1}, n[1]["children"] = {0};
            }).find("cycle"),
            std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["roots"] = {-3}; }).find("roots[0]"), std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["skins"][0]["joints"][0] = 1 << 30; }).find("joints[0]"),
            std::string::npos);
}

TEST(WorkerFormat, LiesAboutTheMapAreRefused) {
  EXPECT_NE(refusal_after([](json& j) { j["humanoid"]["nodes"][0] = 99999; }).find("humanoid.nodes[0]"), std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["humanoid"]["nodes"][1] = j["humanoid"]["nodes"][0]; }).find("two slots"),
            std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["humanoid"]["nodes"][4] = -1; }).find("head"), std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["humanoid"]["humanoid"] = false; }).find("not a humanoid"), std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["humanoid"]["forward"] = {0, 0, 5}; }).find("unit"), std::string::npos);
}

TEST(WorkerFormat, NumbersStringsAndSizesAreBounded) {
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["nodes"][0]["t"][0] = 1e39; }).find("not finite"), std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["nodes"][0]["t"][0] = nullptr; }).find("not a number"),
            std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["nodes"][0]["name"] = std::string(100000, 'x'); }).find("bytes"),
            std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j["skeleton"]["nodes"][0]["r"] = {0, 0, 0, 0}; }).find("quaternion"),
            std::string::npos);
  EXPECT_NE(refusal_after([](json& j) { j.erase("sandbox"); }).find("sandbox"), std::string::npos);
  std::string error;
  AnswerLimits small;
  small.max_nodes = 3;
  EXPECT_FALSE(decode_answer(encode_answer(knight_answer()), small, error));
  EXPECT_NE(error.find("over 3"), std::string::npos) << error;
}

TEST(WorkerFormat, ADeepOrHugeAnswerIsRefusedBeforeItIsParsed) {
  std::string error;
  const std::string deep = std::string(200000, '[') + std::string(200000, ']');
  EXPECT_FALSE(decode_answer(deep, AnswerLimits{}, error));
  EXPECT_NE(error.find("deep"), std::string::npos) << error;
  AnswerLimits small;
  small.max_bytes = 100;
  EXPECT_FALSE(decode_answer(std::string(101, ' '), small, error));
  EXPECT_NE(error.find("over 100 bytes"), std::string::npos) << error;
  EXPECT_FALSE(decode_answer("not json", AnswerLimits{}, error));
}

TEST(WorkerFormat, RequestsRoundTripAndTruncationsAreRefused) {
  WorkerRequest r;
  r.name = "scene.gltf";
  r.bytes = {'{', '}'};
  r.buffers.push_back({"scene.bin", {1, 2, 3}});
  r.images = {"tex.png"};
  r.limits.max_nodes = 42;
  const auto bytes = encode_request(r);
  std::string error;
  auto back = decode_request(bytes, error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->bytes, r.bytes);
  ASSERT_EQ(back->buffers.size(), 1u);
  EXPECT_EQ(back->buffers[0].second, (std::vector<uint8_t>{1, 2, 3}));
  EXPECT_EQ(back->images, r.images);
  EXPECT_EQ(back->limits.max_nodes, 42u);
  EXPECT_FALSE(decode_request(std::span(bytes).first(bytes.size() - 1), error));
  EXPECT_NE(error.find("cut short"), std::string::npos) << error;
}

}  // namespace
}  // namespace embody::worker
