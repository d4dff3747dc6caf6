cmake_minimum_required(VERSION 3.25)
project(embody VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
# Release keeps debug info so profiles and crash reports stay readable.
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -g -DNDEBUG")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG")

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(EMBODY_SANITIZE "Build with ASan + UBSan" OFF)
option(EMBODY_TSAN "Build with TSan" OFF)
option(EMBODY_TESTS "Build tests and benchmarks" ON)
option(EMBODY_SIM "Build the load simulator embody-sim (tests/sim), tests or not" ON)
# Sanitizer builds keep line tables only (-g1) at -O1, as the sanitizers' own documentation
# suggests: their reports need file:line, not variables, and optimising and describing the
# Beast-heavy files is most of their compile time, which CI pays for ASan and TSan both
# (ws_connection_tls under ASan: 539 s with -O2 -g, 391 s with -O2 -g1 on a loaded machine;
# 222 s with -O2 -g1 and 137 s with -O1 -g1 on a quieter one).
if(EMBODY_SANITIZE OR EMBODY_TSAN)
  set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O1 -g1 -DNDEBUG")
endif()
if(EMBODY_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(EMBODY_TSAN)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

find_package(Threads REQUIRED)
find_package(Boost 1.81 REQUIRED CONFIG)
find_package(TinyGLTF REQUIRED CONFIG)
find_package(glm REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(spdlog REQUIRED)

# A library whose headers are included as <embody/NAME/x.hpp> while they stay beside their
# sources: the library gets an include root of its own in the build tree holding one symbolic
# link, embody/NAME -> FOLDER, so a target sees the headers of exactly the libraries it links.
#   embody_library(TARGET NAME FOLDER [STATIC|SHARED] sources...)
function(embody_library target name folder)
  add_library(${target} ${ARGN})
  set(root ${CMAKE_BINARY_DIR}/include/${name})
  file(MAKE_DIRECTORY ${root}/embody)
  file(REMOVE ${root}/embody/${name})
  file(CREATE_LINK ${folder} ${root}/embody/${name} SYMBOLIC)
  target_include_directories(${target} PUBLIC ${root})
endfunction()

if(EMBODY_TESTS)
  enable_testing()
endif()
add_subdirectory(common)
add_subdirectory(protocol)
add_subdirectory(server)
# Operators load-test with embody-sim, so it is no test: built by default, and its own tests only
# with EMBODY_TESTS (tests/sim/CMakeLists.txt). The server's image turns it off (docker/Dockerfile).
if(EMBODY_SIM)
  add_subdirectory(tests/sim)
endif()
if(EMBODY_TESTS)
  add_subdirectory(tests)
endif()
