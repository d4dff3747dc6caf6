# embody-sim (issue 7): simulated users against a real server. Operators load-test with it, so it
# is built by default (EMBODY_SIM, from the top level), with or without EMBODY_TESTS; its own tests
# (the end of this file) need GoogleTest and come with EMBODY_TESTS only.

# The client's WebSocket framing: the handshake's SHA-1 and base64, and the handshake key's
# random bytes, are OpenSSL's (already the server's dependency).
find_package(OpenSSL REQUIRED)
add_library(embody_sim_core STATIC
  sim_options.cpp
  motion.cpp
  metrics_scrape.cpp
  ws_client_framing.cpp
  shard_send.cpp
  shard_receive.cpp
  shard_pacer.cpp
  user_session.cpp
  report.cpp
  sim_clock.cpp
  load_run.cpp
)
target_include_directories(embody_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_sim_core
  PUBLIC embody_protocol embody_eval embody_os Boost::headers Threads::Threads nlohmann_json::nlohmann_json
  PRIVATE OpenSSL::Crypto)

# The chaos mode (issue 13): embody-sim --chaos SECONDS. Redis is read with hiredis (pkg-config,
# as the server does: Debian's CMake config for it is broken).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CHAOS_HIREDIS REQUIRED IMPORTED_TARGET hiredis)
add_library(embody_sim_chaos STATIC
  chaos_options.cpp
  chaos_schedule.cpp
  chaos_invariants.cpp
  chaos_book.cpp
  chaos_link.cpp
  chaos_actor_base.cpp
  chaos_session.cpp
  chaos_observers.cpp
  chaos_rogues.cpp
  chaos_abrupt.cpp
  chaos_malformed.cpp
  chaos_probe.cpp
  chaos_report.cpp
  chaos_run.cpp
)
target_link_libraries(embody_sim_chaos PUBLIC embody_sim_core PRIVATE PkgConfig::CHAOS_HIREDIS)

add_executable(embody-sim main.cpp)
target_link_libraries(embody-sim PRIVATE embody_sim_chaos embody_sim_core)

if(NOT EMBODY_TESTS)
  return()
endif()

find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests of the simulator's parts (the client framing against Beast on loopback among them)
# and the CI smoke test (a real server, 50 users, 5 s).
add_executable(sim_tests sim_test.cpp ws_client_framing_test.cpp chaos_test.cpp)
target_include_directories(sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/server)
target_link_libraries(sim_tests PRIVATE embody_sim_chaos embody_sim_core embody_test_support GTest::gtest_main)
add_dependencies(sim_tests embody-server embody-sim chaos_smoke_test)
gtest_discover_tests(sim_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)

# chaos_smoke: a real server (with a real Redis when redis-server is installed), the chaos mode for
# 20 s with a fixed seed; exit 0 and checks made. Its own binary so that ctest names it
# chaos_smoke and runs it alone (it takes half a minute).
add_executable(chaos_smoke_test chaos_smoke_test.cpp)
target_include_directories(chaos_smoke_test PRIVATE ${PROJECT_SOURCE_DIR}/tests/server)
target_link_libraries(chaos_smoke_test PRIVATE embody_test_support GTest::gtest_main nlohmann_json::nlohmann_json)
add_dependencies(chaos_smoke_test embody-server embody-sim)
add_test(NAME chaos_smoke COMMAND chaos_smoke_test)
set_tests_properties(chaos_smoke PROPERTIES TIMEOUT 180 RUN_SERIAL TRUE)
