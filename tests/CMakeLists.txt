find_package(GTest REQUIRED)
# Benchmarks measure speed and run by hand, never in ctest: a sanitizer build leaves them out
# (CMakePresets.json), which keeps CI's ASan build shorter.
option(EMBODY_BENCHMARKS "Build the benchmarks" ON)
if(EMBODY_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()
include(GoogleTest)

# Shared test helpers: where the corpus lives, temporary folders (which files of a folder are
# avatars is the library's own rule: embody_avatar).
add_library(embody_test_support INTERFACE)
target_include_directories(embody_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/support)
target_link_libraries(embody_test_support INTERFACE embody_avatar)
target_compile_definitions(embody_test_support INTERFACE
  EMBODY_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  EMBODY_BINARY_DIR="${PROJECT_BINARY_DIR}")

# Where the hostile-file corpus is made (tests/hostile), for the loader's tests and the fuzz seeds.
set(EMBODY_HOSTILE_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/hostile/corpus)
add_subdirectory(hostile)
add_subdirectory(common)
add_subdirectory(protocol)
add_subdirectory(server)
add_subdirectory(browser)
add_subdirectory(fuzz)
# The load benchmark (tests/load/run.sh) and its floor, a benchmark too (no test runs them); the
# simulator it drives, tests/sim, is added from the top level (it is built without the tests too).
if(EMBODY_BENCHMARKS)
  add_subdirectory(load)
endif()
