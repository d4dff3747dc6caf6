// WsConnection on the TLS stream (definitions: ws_connection_impl.hpp).
#include "net/ws_connection_impl.hpp"

namespace embody::server {

template class WsConnection<TlsStream>;

}  // namespace embody::server
