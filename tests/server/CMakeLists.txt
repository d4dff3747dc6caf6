find_package(OpenSSL REQUIRED)

add_library(embody_ws_test_client STATIC ws_test_client.cpp)
target_include_directories(embody_ws_test_client PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_ws_test_client PUBLIC Boost::headers Threads::Threads OpenSSL::SSL OpenSSL::Crypto
  PRIVATE nlohmann_json::nlohmann_json)

add_executable(server_tests server_test.cpp hands_test.cpp calibration_test.cpp)
target_link_libraries(server_tests PRIVATE embody_ws_test_client embody_common embody_protocol embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(server_tests embody-server)
gtest_discover_tests(server_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

find_package(PkgConfig REQUIRED)
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)
add_executable(cluster_tests cluster_test.cpp cluster_upload_test.cpp)
# embody_server_core for session/jwt.hpp: tokens signed as a deployment's issuer would.
target_link_libraries(cluster_tests PRIVATE embody_ws_test_client embody_protocol embody_server_core embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json PkgConfig::HIREDIS)
add_dependencies(cluster_tests embody-server)
gtest_discover_tests(cluster_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# The server's own parts without sockets: the session phase machine, input policing, token
# buckets, LatestValue, the snapshot pool, config precedence, room lifecycle, tokens, address
# groups, the per-address rate table and connection limiter.
add_executable(server_unit_tests
  unit/jwt_test.cpp
  unit/session_phase_test.cpp
  unit/input_policy_test.cpp
  unit/latest_value_test.cpp
  unit/snapshot_pool_test.cpp
  unit/voice_relay_test.cpp
  unit/config_test.cpp
  unit/room_lifecycle_test.cpp
  unit/worker_format_test.cpp
  unit/avatar_registry_test.cpp
  unit/address_group_test.cpp
  unit/rate_table_test.cpp
  unit/connection_limiter_test.cpp
)
target_link_libraries(server_unit_tests PRIVATE embody_server_core embody_test_support GTest::gtest_main)
gtest_discover_tests(server_unit_tests DISCOVERY_TIMEOUT 30)

# The avatar worker as real processes: the real one, and scripts that crash, hang, spin or lie.
add_executable(avatar_worker_tests avatar_worker_test.cpp)
target_link_libraries(avatar_worker_tests PRIVATE embody_ws_test_client embody_server_core embody_test_support GTest::gtest_main
  nlohmann_json::nlohmann_json)
add_dependencies(avatar_worker_tests embody-avatar-worker)
gtest_discover_tests(avatar_worker_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# Hostile files (issue 26) through the upload route and among the bundled avatars.
add_executable(hostile_upload_tests hostile_upload_test.cpp)
target_link_libraries(hostile_upload_tests PRIVATE embody_ws_test_client embody_protocol embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(hostile_upload_tests embody-server hostile_corpus)
gtest_discover_tests(hostile_upload_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 180)

add_executable(upload_tests upload_test.cpp)
target_link_libraries(upload_tests PRIVATE embody_ws_test_client embody_server_core embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(upload_tests embody-server)
gtest_discover_tests(upload_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

add_executable(security_tests security_test.cpp)
target_link_libraries(security_tests PRIVATE embody_ws_test_client embody_server_core embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(security_tests embody-server)
gtest_discover_tests(security_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# The "voice" extension: relay, limits, tokens.
add_executable(voice_tests voice_test.cpp)
target_link_libraries(voice_tests PRIVATE embody_ws_test_client embody_server_core embody_protocol embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(voice_tests embody-server)
gtest_discover_tests(voice_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# One room tick (IK + encode) for 25 users, no network (target: under 100 us).
if(EMBODY_BENCHMARKS)
  add_executable(room_tick_bench room_tick_bench.cpp)
  target_link_libraries(room_tick_bench PRIVATE embody_server_core embody_test_support benchmark::benchmark)
endif()

# Fault tests (issue 9): stalled reader, 200 drops, malformed flood, bad poses, SIGTERM under load.
# Serial: they compare snapshot rates and open hundreds of sockets.
add_executable(fault_tests fault_test.cpp)
target_link_libraries(fault_tests PRIVATE embody_ws_test_client embody_protocol embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(fault_tests embody-server)
gtest_discover_tests(fault_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# TLS (issue 9): https, wss, plain clients on the TLS port, refused certificates; the certificate
# is generated at test time.
add_executable(tls_tests tls_test.cpp)
target_link_libraries(tls_tests PRIVATE embody_ws_test_client embody_protocol embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json OpenSSL::SSL OpenSSL::Crypto)
add_dependencies(tls_tests embody-server)
gtest_discover_tests(tls_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 60)

# Reliability regressions (issue 13): one test per trigger, asserting the redesign's behaviour
# (a slow member during broadcasts, a join with held snapshots, ghost members, idle TCP and EMFILE,
# the smaller ones). Serial: they open hundreds of sockets and measure the server's CPU time.
add_executable(reliability_tests reliability_test.cpp)
target_link_libraries(reliability_tests PRIVATE embody_ws_test_client embody_protocol embody_test_support
  embody_server_core GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(reliability_tests embody-server)
gtest_discover_tests(reliability_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# The cluster triggers of issue 13 against a real redis-server: ghosts with --redis, claims of
# rooms never created, a split brain that must heal.
add_executable(cluster_reliability_tests cluster_reliability_test.cpp)
target_link_libraries(cluster_reliability_tests PRIVATE embody_ws_test_client embody_protocol embody_test_support
  GTest::gtest_main nlohmann_json::nlohmann_json PkgConfig::HIREDIS)
add_dependencies(cluster_reliability_tests embody-server)
gtest_discover_tests(cluster_reliability_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
