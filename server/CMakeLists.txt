find_package(PkgConfig REQUIRED)
find_package(OpenSSL REQUIRED)
# Debian's hiredis CMake config is broken; pkg-config works.
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)

add_library(embody_server_core
  config.cpp
  metrics.cpp
  static_files.cpp
  avatar_registry.cpp
  server_state.cpp
  session_registry.cpp
  http_routes.cpp
  http_session.cpp
  tls_context.cpp
  listener.cpp
  websocket_session.cpp
  room.cpp
  room_snapshot.cpp
  logging.cpp
  cluster_directory.cpp
  jwt.cpp
  origin_check.cpp
)
target_include_directories(embody_server_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_server_core
  PUBLIC embody_common embody_protocol Boost::headers spdlog::spdlog Threads::Threads OpenSSL::SSL OpenSSL::Crypto
  PRIVATE nlohmann_json::nlohmann_json PkgConfig::HIREDIS)

add_executable(embody-server main.cpp)
target_link_libraries(embody-server PRIVATE embody_server_core)
