// WsConnection on the plain TCP stream (definitions: ws_connection_impl.hpp).
#include "net/ws_connection_impl.hpp"

namespace embody::server {

template class WsConnection<PlainStream>;

}  // namespace embody::server
