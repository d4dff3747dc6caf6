# embody-server, one library per concern (includes read "rooms/room.hpp" from this folder):
#   app/      config, metrics, logging and main.cpp
#   avatars/  the avatar catalog, uploads, the content hash, the avatar worker's client
#   worker/   embody-avatar-worker: loads and classifies one untrusted file in a sandbox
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
)
target_include_directories(embody_server_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_server_app
  PUBLIC embody_avatar embody_recognize embody_ik embody_os embody_protocol spdlog::spdlog Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json)

# What the server and its avatar worker say to each other (worker/worker_format): both sides
# decode what the other sends as untrusted.
add_library(embody_worker_format STATIC worker/worker_format.cpp)
target_include_directories(embody_worker_format PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(embody_worker_format PUBLIC embody_avatar embody_recognize PRIVATE embody_protocol nlohmann_json::nlohmann_json)

# The avatar worker: one process per file, sandboxed (worker/sandbox), linked with the avatar
# libraries only: no sockets, no server code.
add_executable(embody-avatar-worker worker/worker_main.cpp worker/sandbox.cpp)
target_link_libraries(embody-avatar-worker PRIVATE embody_worker_format embody_recognize embody_ik
  nlohmann_json::nlohmann_json)

add_library(embody_server_avatars STATIC
  avatars/avatar_loader.cpp
  avatars/avatar_registry.cpp
  avatars/avatar_uploads.cpp
  avatars/avatar_worker_client.cpp
  avatars/content_hash.cpp
)
target_link_libraries(embody_server_avatars
  PUBLIC embody_server_app embody_worker_format
  PRIVATE nlohmann_json::nlohmann_json OpenSSL::Crypto)
# The server runs the worker: build it with the server.
add_dependencies(embody_server_avatars embody-avatar-worker)

add_library(embody_server_rooms STATIC
  rooms/room.cpp
  rooms/room_manager.cpp
  rooms/room_snapshot.cpp
  rooms/voice_relay.cpp
)
target_link_libraries(embody_server_rooms PUBLIC embody_server_avatars Boost::headers)

add_library(embody_server_cluster STATIC cluster/cluster_directory.cpp cluster/redis_avatar_store.cpp)
target_link_libraries(embody_server_cluster PUBLIC embody_server_avatars PRIVATE PkgConfig::HIREDIS)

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
