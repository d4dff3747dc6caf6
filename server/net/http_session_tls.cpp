// HttpSession on the TLS stream (definitions: http_session_impl.hpp).
#include "net/http_session_impl.hpp"

namespace embody::server {

template class HttpSession<TlsStream>;

}  // namespace embody::server
