# Fuzz targets (issue 9): the glTF/GLB loader + classifier, the BVH reader, the HTTP request path;
# and the wire protocol's decoders (issue 5), at the end of this file.
#
# In every build, <name>_fuzz_smoke runs the target (<name>_fuzz.cpp) through fuzz_driver.cpp on
# the seed corpus and a fixed number of deterministic mutations: a ctest test each.
# With clang, <name>_fuzz is also a real libFuzzer target (ASan + UBSan). tests/fuzz/run.sh
# SECONDS makes its own clang build with the whole project instrumented and runs each.
#
# Seeds are made at build time from real inputs by make_seeds.sh: the default avatars, the
# corpus avatars, the glTF-Validator's assets and BVH clips when the corpus is there
# (EMBODY_CORPUS, else ../shared/corpus), the hostile-file corpus (tests/hostile), a few HTTP
# requests.

set(EMBODY_FUZZ_SEEDS ${CMAKE_CURRENT_BINARY_DIR}/seeds)
file(GLOB _default_avatars ${PROJECT_SOURCE_DIR}/assets/avatars/*.glb)
add_custom_command(
  OUTPUT ${EMBODY_FUZZ_SEEDS}/stamp
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.sh ${EMBODY_FUZZ_SEEDS} ${PROJECT_SOURCE_DIR} ${EMBODY_HOSTILE_CORPUS}
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.sh ${_default_avatars} ${EMBODY_HOSTILE_CORPUS}/manifest.json
  COMMENT "fuzz seed corpus")
add_custom_target(fuzz_seeds ALL DEPENDS ${EMBODY_FUZZ_SEEDS}/stamp)
add_dependencies(fuzz_seeds hostile_corpus)

# name, libraries, smoke iterations (each smoke run takes seconds, not minutes)
function(embody_fuzz_target name iterations)
  set(libs ${ARGN})
  add_executable(${name}_fuzz_smoke ${name}_fuzz.cpp fuzz_driver.cpp)
  target_link_libraries(${name}_fuzz_smoke PRIVATE ${libs})
  add_dependencies(${name}_fuzz_smoke fuzz_seeds)
  add_test(NAME ${name}_fuzz_smoke
           COMMAND ${name}_fuzz_smoke ${iterations} ${EMBODY_FUZZ_SEEDS}/${name}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(${name}_fuzz_smoke PROPERTIES TIMEOUT 300)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_executable(${name}_fuzz ${name}_fuzz.cpp)
    target_link_libraries(${name}_fuzz PRIVATE ${libs})
    target_compile_options(${name}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
    add_dependencies(${name}_fuzz fuzz_seeds)
  endif()
endfunction()

embody_fuzz_target(gltf 3000 embody_common)
embody_fuzz_target(bvh 20000 embody_common)
embody_fuzz_target(http 50000 embody_server_core embody_test_support Boost::headers)

# The protocol's decoders: pose and snapshot frames, client and server control JSON
# (protocol_fuzz.cpp). Its smoke run has a driver of its own (protocol_fuzz_smoke.cpp): the seeds
# are the golden vectors, mutated in memory, and it writes them out as files for the libFuzzer
# target (run.sh). With clang, protocol_fuzz compiles the library's sources in so that libFuzzer
# sees their coverage (run by hand: protocol_fuzz -max_total_time=60 CORPUS_DIR, or run.sh).
add_executable(protocol_fuzz_smoke protocol_fuzz.cpp protocol_fuzz_smoke.cpp)
target_include_directories(protocol_fuzz_smoke PRIVATE ${PROJECT_SOURCE_DIR}/tests/protocol)  # golden_json.hpp
target_link_libraries(protocol_fuzz_smoke PRIVATE embody_protocol nlohmann_json::nlohmann_json)
add_test(NAME protocol_fuzz_smoke
         COMMAND protocol_fuzz_smoke ${PROJECT_SOURCE_DIR}/protocol/golden/vectors.json 100000)

if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  file(GLOB _protocol_sources ${PROJECT_SOURCE_DIR}/protocol/*.cpp)
  add_executable(protocol_fuzz protocol_fuzz.cpp ${_protocol_sources})
  target_include_directories(protocol_fuzz PRIVATE ${CMAKE_BINARY_DIR}/include/protocol)
  target_link_libraries(protocol_fuzz PRIVATE Boost::headers nlohmann_json::nlohmann_json)
  target_compile_options(protocol_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(protocol_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
