# embody-server, one library per concern (includes read "rooms/room.hpp" from this folder):
#   app/      config, metrics, logging, the avatar catalog (shared by all) and main.cpp
#   rooms/    room, manager, tick, snapshot pool: no sockets
#   cluster/  the Redis room directory: no Asio
#   session/  the client protocol's phases, input policing, tokens: no sockets
#   net/      listener, HTTP, TLS, WebSocket transport
find_package(PkgConfig REQUIRED)
find_package(OpenSSL REQUIRED)
# Debian's hiredis CMake config is broken; pkg-config works.
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)

add_library(embody_server_app STATIC
  app/config.cpp
  app/metrics.cpp
  app/logging.cpp
  app/avatar_registry.cpp
  app/avatar_uploads.cpp
  app/content_hash.cpp
)
target_include_directories(embody_server_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_server_app
  PUBLIC embody_avatar embody_recognize embody_ik embody_os embody_protocol spdlog::spdlog Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto)

add_library(embody_server_rooms STATIC
  rooms/room.cpp
  rooms/room_manager.cpp
  rooms/room_snapshot.cpp
  rooms/voice_relay.cpp
)
target_link_libraries(embody_server_rooms PUBLIC embody_server_app Boost::headers)

add_library(embody_server_cluster STATIC cluster/cluster_directory.cpp cluster/redis_avatar_store.cpp)
target_link_libraries(embody_server_cluster PUBLIC embody_server_app PRIVATE PkgConfig::HIREDIS)

add_library(embody_server_session STATIC
  session/client_session.cpp
  session/input_policy.cpp
  session/session_phase.cpp
  session/session_registry.cpp
  session/jwt.cpp
)
target_link_libraries(embody_server_session
  PUBLIC embody_server_rooms embody_server_cluster OpenSSL::Crypto
  PRIVATE nlohmann_json::nlohmann_json)

add_library(embody_server_net STATIC
  net/listener.cpp
  net/connection_limiter.cpp
  net/http_session_plain.cpp
  net/http_session_tls.cpp
  net/http_routes.cpp
  net/http_upload.cpp
  net/static_files.cpp
  net/tls_context.cpp
  net/origin_check.cpp
  net/ws_connection_plain.cpp
  net/ws_connection_tls.cpp
)
target_link_libraries(embody_server_net
  PUBLIC embody_server_session Boost::headers OpenSSL::SSL OpenSSL::Crypto
  PRIVATE nlohmann_json::nlohmann_json)

# Everything but main: what the tests and benchmarks link.
add_library(embody_server_core INTERFACE)
target_link_libraries(embody_server_core INTERFACE embody_server_net)

add_executable(embody-server app/main.cpp)
target_link_libraries(embody-server PRIVATE embody_server_core nlohmann_json::nlohmann_json)
