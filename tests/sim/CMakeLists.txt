# embody-sim (issue 7): simulated users against a real server; the load benchmark's driver.
add_library(embody_sim_core STATIC
  sim_options.cpp
  motion.cpp
  metrics_scrape.cpp
  user_session.cpp
  report.cpp
)
target_include_directories(embody_sim_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_sim_core
  PUBLIC embody_protocol embody_common Boost::headers Threads::Threads nlohmann_json::nlohmann_json)

add_executable(embody-sim main.cpp)
target_link_libraries(embody-sim PRIVATE embody_sim_core)

# The load benchmark's floor lives with the benchmark script (tests/load/).
add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/../load ${CMAKE_CURRENT_BINARY_DIR}/load)

# Unit tests of the simulator's parts and the CI smoke test (a real server, 50 users, 5 s).
add_executable(sim_tests sim_test.cpp)
target_include_directories(sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/server)
target_link_libraries(sim_tests PRIVATE embody_sim_core embody_test_support GTest::gtest_main)
add_dependencies(sim_tests embody-server embody-sim)
gtest_discover_tests(sim_tests DISCOVERY_TIMEOUT 30 PROPERTIES TIMEOUT 120)
