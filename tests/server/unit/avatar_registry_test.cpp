// The registry's memory over many evictions (issue 26: evicted uploads were kept for ever):
// unlisted avatars are freed once no one has worn them for the grace period, never while worn.
#include <gtest/gtest.h>

#include "avatars/avatar_registry.hpp"
#include "test_paths.hpp"

namespace embody::server {
namespace {

std::unique_ptr<Avatar> upload_of_knight(const std::string& id) {
  BuiltAvatar built = build_avatar(test::source_dir() / "assets" / "avatars" / "kaykit_knight.glb", id, LoadOptions{});
  EXPECT_TRUE(built.avatar) << built.reason;
  built.avatar->uploaded = true;
  return std::move(built.avatar);
}

TEST(AvatarRegistry, EvictedUploadsAreFreedOnceNoOneWearsThem) {
  auto registry = AvatarRegistry::load(test::source_dir() / "assets" / "avatars", 20u << 20);
  registry->set_retired_grace(std::chrono::seconds(0));
  ASSERT_TRUE(registry->add(upload_of_knight("worn")));
  const Avatar* worn = registry->find("worn");
  worn->wearers.fetch_add(1);
  EXPECT_FALSE(registry->retire("worn")) << "a worn upload is never unlisted";
  worn->wearers.fetch_sub(1);
  ASSERT_TRUE(registry->retire("worn"));
  for (int i = 0; i < 50; ++i) {
    const std::string id = "upload" + std::to_string(i);
    ASSERT_TRUE(registry->add(upload_of_knight(id)));
    ASSERT_TRUE(registry->retire(id));
  }
  // Each retire frees the ones before it: one is left, not 51.
  EXPECT_EQ(registry->retired(), 1u);
}

TEST(AvatarRegistry, AnUnlistedAvatarStillWornStaysInMemory) {
  auto registry = AvatarRegistry::load(test::source_dir() / "assets" / "avatars", 20u << 20);
  registry->set_retired_grace(std::chrono::seconds(0));
  ASSERT_TRUE(registry->add(upload_of_knight("a")));
  ASSERT_TRUE(registry->retire("a"));
  ASSERT_TRUE(registry->add(upload_of_knight("b")));
  const Avatar* b = registry->find("b");
  ASSERT_TRUE(registry->retire("b"));
  b->wearers.fetch_add(1);  // still held by a session that is about to let go
  ASSERT_TRUE(registry->add(upload_of_knight("c")));
  ASSERT_TRUE(registry->retire("c"));
  EXPECT_EQ(registry->retired(), 2u) << "b is worn, c is new; a is gone";
  EXPECT_EQ(b->id, "b");  // still readable
  b->wearers.fetch_sub(1);
}

}  // namespace
}  // namespace embody::server
