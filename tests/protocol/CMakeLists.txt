# protocol tests (issue 5): unit tests, golden vectors (C++ and node), benchmark.

add_executable(protocol_tests
  protocol_error_test.cpp
  byte_io_test.cpp
  quat_pack_test.cpp
  pose_frame_test.cpp
  snapshot_frame_test.cpp
  snapshot_scan_test.cpp
  hands_test.cpp
  message_parse_test.cpp
  message_json_test.cpp
  golden_test.cpp
  alloc_counter.cpp
)
target_link_libraries(protocol_tests PRIVATE
  embody_protocol embody_test_support GTest::gtest_main nlohmann_json::nlohmann_json)
gtest_discover_tests(protocol_tests DISCOVERY_TIMEOUT 30)

# Writes protocol/golden/vectors.json; run by hand, never by the build (the file is committed).
add_executable(protocol_make_golden make_golden.cpp)
target_link_libraries(protocol_make_golden PRIVATE embody_protocol nlohmann_json::nlohmann_json)

if(EMBODY_BENCHMARKS)
  add_executable(protocol_bench protocol_bench.cpp)
  target_link_libraries(protocol_bench PRIVATE embody_protocol benchmark::benchmark)
endif()

# The browser codec against the same vectors, with node's own test runner (node >= 18).
# Skipped, not failed, on a machine without node.
find_program(NODE_EXECUTABLE node)
if(NODE_EXECUTABLE)
  execute_process(COMMAND ${NODE_EXECUTABLE} --version OUTPUT_VARIABLE _node_version
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(REGEX REPLACE "^v([0-9]+).*" "\\1" _node_major "${_node_version}")
  if(_node_major GREATER_EQUAL 18)
    add_test(NAME protocol_js_codec
             COMMAND ${NODE_EXECUTABLE} --test ${CMAKE_CURRENT_SOURCE_DIR}/js/codec.test.mjs)
  else()
    message(STATUS "protocol_js_codec skipped: node ${_node_version} has no --test (needs 18+)")
  endif()
else()
  message(STATUS "protocol_js_codec skipped: node not found")
endif()

# The protocol's fuzz target and its protocol_fuzz_smoke test are with the others in tests/fuzz/.
