// The two byte streams a connection can run on. Sessions are templates on these and are
// instantiated for exactly these two in their .cpp files; only the networking files include this
// (it pulls in OpenSSL's headers), rooms and the registry see ClientSession.
#pragma once

#include <boost/beast/ssl/ssl_stream.hpp>

#include "net/net.hpp"

namespace embody::server {

using PlainStream = beast::tcp_stream;
using TlsStream = beast::ssl_stream<beast::tcp_stream>;

}  // namespace embody::server
