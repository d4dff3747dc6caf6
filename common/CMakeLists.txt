# common/: the avatar libraries, one folder each; headers are included as <embody/FOLDER/x.hpp>
# (embody_library(), top-level CMakeLists.txt). The order is the data flow: a file is loaded
# (avatar), recognised (recognize), rigged and solved (ik); eval measures those against motion
# capture and the research baselines; tool is the embody-avatar command line. No networking.

# glTF/VRM loading, the skeleton, the humanoid slot table, math.
embody_library(embody_avatar avatar ${CMAKE_CURRENT_SOURCE_DIR}/avatar STATIC
  avatar/math.cpp
  avatar/skeleton.cpp
  avatar/gltf_prescan.cpp
  avatar/gltf_loader.cpp
  avatar/vrm_bone_map.cpp
  avatar/humanoid.cpp
  avatar/avatar_files.cpp
)
target_link_libraries(embody_avatar
  PUBLIC glm::glm
  PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)

# Which node is which slot: names, structure, geometry.
embody_library(embody_recognize recognize ${CMAKE_CURRENT_SOURCE_DIR}/recognize STATIC
  recognize/bone_lexicon.cpp
  recognize/rig_graph.cpp
  recognize/body_geometry.cpp
  recognize/classifier.cpp
  recognize/classifier_full.cpp
  recognize/torso_splits.cpp
  recognize/limbs.cpp
  recognize/fingers.cpp
  recognize/evidence.cpp
  recognize/explain.cpp
  recognize/slots_from_vrm.cpp
)
target_link_libraries(embody_recognize PUBLIC embody_avatar)

# The IK rig (plain data built once per avatar), the per-tick solver, its output, input checks.
embody_library(embody_ik ik ${CMAKE_CURRENT_SOURCE_DIR}/ik STATIC
  ik/rig.cpp
  ik/solver.cpp
  ik/calibration_estimator.cpp
  ik/output.cpp
  ik/two_bone.cpp
  ik/tracking_validation.cpp
  ik/apply_output.cpp
  ik/finger_rig.cpp
)
target_link_libraries(embody_ik PUBLIC embody_avatar)

# Measuring the above: the BVH reader, ik-eval, the research baselines.
embody_library(embody_eval eval ${CMAKE_CURRENT_SOURCE_DIR}/eval STATIC
  eval/bvh.cpp
  eval/ik_eval.cpp
  eval/joint_limits.cpp
  eval/seed_classifier.cpp
  eval/baseline_solver.cpp
)
target_link_libraries(embody_eval PUBLIC embody_recognize embody_ik)

# This process's CPU time and resident memory (the server's /metrics, the simulator, the load floor).
embody_library(embody_os os ${CMAKE_CURRENT_SOURCE_DIR}/os STATIC os/process_stats.cpp)

# Everything above, for the tests and benchmarks that use several of them.
add_library(embody_common INTERFACE)
target_link_libraries(embody_common INTERFACE embody_avatar embody_recognize embody_ik embody_eval embody_os)

add_executable(embody-avatar
  tool/main.cpp
  tool/inspect_command.cpp
  tool/classify_command.cpp
  tool/ik_eval_command.cpp
  tool/ik_table_command.cpp
)
target_link_libraries(embody-avatar PRIVATE embody_eval nlohmann_json::nlohmann_json)
