// HttpSession on the plain TCP stream (definitions: http_session_impl.hpp).
#include "net/http_session_impl.hpp"

namespace embody::server {

template class HttpSession<PlainStream>;

}  // namespace embody::server
