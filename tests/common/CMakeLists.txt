add_executable(common_tests
  gltf_loader_test.cpp
  default_avatars_test.cpp
)
target_link_libraries(common_tests PRIVATE embody_common embody_test_support GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(common_tests DISCOVERY_TIMEOUT 30)

add_executable(common_bench
  gltf_loader_bench.cpp
)
target_link_libraries(common_bench PRIVATE embody_common embody_test_support benchmark::benchmark)
