#include "server_state.hpp"

#include "cluster_directory.hpp"
#include "room_manager.hpp"
#include "session_registry.hpp"

namespace embody::server {

ServerState::ServerState() = default;
ServerState::~ServerState() = default;

}  // namespace embody::server
