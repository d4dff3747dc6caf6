add_library(embody_common
  math.cpp
  skeleton.cpp
  gltf_loader.cpp
  vrm_humanoid.cpp
  humanoid.cpp
  process_stats.cpp
  bone_lexicon.cpp
  rig_graph.cpp
  body_geometry.cpp
  classifier.cpp
  classifier_seed.cpp
  classifier_full.cpp
  classifier_vrm.cpp
  bvh.cpp
  ik_rig.cpp
  ik_solver.cpp
  ik_baseline.cpp
  ik_output.cpp
  two_bone_ik.cpp
  tracking_validation.cpp
  ik_apply.cpp
  ik_eval.cpp
)
target_include_directories(embody_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_common
  PUBLIC glm::glm
  PRIVATE TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)

add_executable(embody-avatar
  avatar_tool/main.cpp
  avatar_tool/inspect_command.cpp
  avatar_tool/classify_command.cpp
  avatar_tool/ik_eval_command.cpp
)
target_link_libraries(embody-avatar PRIVATE embody_common nlohmann_json::nlohmann_json)
