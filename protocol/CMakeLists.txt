# embody_protocol: control messages (nlohmann-json), binary frames, quaternion packing.
# No networking here: the server and the simulator link it; the browser twin is js/.
# Headers: <embody/protocol/x.hpp> (embody_library(), top-level CMakeLists.txt).
embody_library(embody_protocol protocol ${CMAKE_CURRENT_SOURCE_DIR}
  protocol_error.cpp
  quat_pack.cpp
  hands_block.cpp
  pose_frame.cpp
  snapshot_frame.cpp
  snapshot_scan.cpp
  voice_frame.cpp
  message_json.cpp
  message_parse.cpp
)
# Boost.System is header-only in 1.81 (error_code, result); nlohmann stays out of the headers.
target_link_libraries(embody_protocol
  PUBLIC Boost::headers
  PRIVATE nlohmann_json::nlohmann_json)
