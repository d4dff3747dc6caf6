#include "app/config.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace embody::server {
namespace {

struct Env {
  std::vector<std::string> storage;
  std::vector<char*> ptrs;
  explicit Env(std::vector<std::string> vars) : storage(std::move(vars)) {
    for (auto& s : storage) ptrs.push_back(s.data());
    ptrs.push_back(nullptr);
  }
  char** envp() { return ptrs.data(); }
};

std::filesystem::path write_file(const std::string& text) {
  auto p = std::filesystem::temp_directory_path() / ("embody_config_test_" + std::to_string(::getpid()) + ".conf");
  std::ofstream(p) << text;
  return p;
}

TEST(Config, FlagsOverEnvironmentOverFileOverDefaults) {
  const auto file = write_file("tick-rate = 30\nmax-rooms = 7\nport = 9000 # a comment\nmax-http-connections = 9\n");
  Env env({"EMBODY_TICK_RATE=45", "EMBODY_PORT=9100", "HOME=/nowhere"});
  auto r = parse_config({"--config", file.string(), "--port", "9200"}, env.envp());
  ASSERT_TRUE(r.config) << r.message;
  EXPECT_EQ(r.config->port, 9200);                       // flag
  EXPECT_DOUBLE_EQ(r.config->tick_rate, 45.0);           // environment over file
  EXPECT_EQ(r.config->limits.max_rooms, 7u);             // file over default
  EXPECT_EQ(r.config->limits.max_http_connections, 9u);  // the new limits read like the others
  EXPECT_EQ(r.config->limits.max_users_per_room, Limits{}.max_users_per_room);  // default
  std::filesystem::remove(file);
}

TEST(Config, ConfigFileFromTheEnvironmentAndFlagEqualsForm) {
  const auto file = write_file("max-handshakes-per-ip = 3\n");
  Env env({"EMBODY_CONFIG=" + file.string()});
  auto r = parse_config({"--max-rooms=11"}, env.envp());
  ASSERT_TRUE(r.config) << r.message;
  EXPECT_EQ(r.config->limits.max_handshakes_per_ip, 3u);
  EXPECT_EQ(r.config->limits.max_rooms, 11u);
  std::filesystem::remove(file);
}

TEST(Config, PerAddressLimitsReadLikeEveryOtherSetting) {
  EXPECT_EQ(Limits{}.max_connections_per_ip, 100u);
  EXPECT_DOUBLE_EQ(Limits{}.max_rooms_per_minute, 60.0);
  const auto file = write_file("max-connections-per-ip = 7\nmax-rooms-per-minute = 9\n");
  Env env({"EMBODY_MAX_ROOMS_PER_MINUTE=12"});
  auto r = parse_config({"--config", file.string()}, env.envp());
  ASSERT_TRUE(r.config) << r.message;
  EXPECT_EQ(r.config->limits.max_connections_per_ip, 7u);       // file
  EXPECT_DOUBLE_EQ(r.config->limits.max_rooms_per_minute, 12);  // environment over file
  r = parse_config({"--max-connections-per-ip", "3", "--max-rooms-per-minute=0.5"}, env.envp());
  ASSERT_TRUE(r.config) << r.message;
  EXPECT_EQ(r.config->limits.max_connections_per_ip, 3u);
  EXPECT_DOUBLE_EQ(r.config->limits.max_rooms_per_minute, 0.5);  // flag
  EXPECT_FALSE(parse_config({"--max-connections-per-ip", "0"}, env.envp()).config);
  EXPECT_FALSE(parse_config({"--max-rooms-per-minute", "0"}, env.envp()).config);
  std::filesystem::remove(file);
}

TEST(Config, BadInputIsRefusedNamingWhatIsWrong) {
  Env env({});
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  for (const Case& c : std::vector<Case>{{{"--no-such", "1"}, "unknown option --no-such"},
                                         {{"--port"}, "--port needs a value"},
                                         {{"--port", "http"}, "is not a number"},
                                         {{"--tick-rate", "0"}, "out of range"},
                                         {{"--max-http-connections", "0"}, "out of range"},
                                         {{"--log-format", "xml"}, "not one of the allowed values"},
                                         {{"stray"}, "unexpected argument"}}) {
    auto r = parse_config(c.args, env.envp());
    EXPECT_FALSE(r.config) << c.args[0];
    EXPECT_EQ(r.exit_code, 2) << c.args[0];
    EXPECT_NE(r.message.find(c.says), std::string::npos) << c.args[0] << ": " << r.message;
  }
  auto missing = parse_config({"--config", "/nonexistent/embody.conf"}, env.envp());
  EXPECT_FALSE(missing.config);
  EXPECT_NE(missing.message.find("/nonexistent/embody.conf"), std::string::npos);
}

TEST(Config, HelpListsEverySettingWithItsVariable) {
  Env env({});
  auto r = parse_config({"--help"}, env.envp());
  EXPECT_FALSE(r.config);
  EXPECT_EQ(r.exit_code, 0);
  for (const char* name : {"--max-connections", "--max-http-connections", "--max-handshakes-per-ip", "--max-connections-per-ip",
                           "EMBODY_MAX_CONNECTIONS_PER_IP", "--max-rooms-per-minute", "EMBODY_TICK_RATE"})
    EXPECT_NE(r.message.find(name), std::string::npos) << name;
}

}  // namespace
}  // namespace embody::server
