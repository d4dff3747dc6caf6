add_executable(common_tests
  bone_lexicon_test.cpp
  classifier_test.cpp
  classifier_variants_test.cpp
  classifier_rigs_test.cpp
  classifier_torso_legs_test.cpp
  classifier_sides_test.cpp
  classifier_hands_test.cpp
  gltf_loader_test.cpp
  gltf_hostile_test.cpp
  gltf_prescan_test.cpp
  gltf_validator_test.cpp
  default_avatars_test.cpp
  bvh_test.cpp
  ik_solver_test.cpp
  ik_eval_test.cpp
  ik_reach_test.cpp
  ik_avatars_test.cpp
  calibration_estimator_test.cpp
  finger_rig_test.cpp
)
target_link_libraries(common_tests PRIVATE embody_common embody_test_support GTest::gtest_main nlohmann_json::nlohmann_json)
# gltf_hostile_test reads the hostile-file corpus that tests/hostile makes at build time.
target_compile_definitions(common_tests PRIVATE EMBODY_HOSTILE_CORPUS="${EMBODY_HOSTILE_CORPUS}")
add_dependencies(common_tests hostile_corpus)
gtest_discover_tests(common_tests DISCOVERY_TIMEOUT 30)

if(EMBODY_BENCHMARKS)
add_executable(common_bench
  gltf_loader_bench.cpp
)
target_link_libraries(common_bench PRIVATE embody_common embody_test_support benchmark::benchmark)

# One full IK solve for a 22-slot avatar (target: <= 2 us median in Release).
add_executable(ik_bench
  ik_bench.cpp
)
target_link_libraries(ik_bench PRIVATE embody_common embody_test_support benchmark::benchmark)

# Classification time per avatar (target: < 1 ms for a 200-joint rig in Release).
add_executable(classifier_bench
  classifier_bench.cpp
)
target_link_libraries(classifier_bench PRIVATE embody_common embody_test_support benchmark::benchmark nlohmann_json::nlohmann_json)
endif()
