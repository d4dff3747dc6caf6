// Asio/Beast aliases shared by the networking files (kept out of headers that common/ or protocol/ see).
#pragma once

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>

namespace embody::server {

namespace net = boost::asio;
namespace beast = boost::beast;
using tcp = net::ip::tcp;

// Logs a network error unless it is the ordinary end of a connection.
void fail(beast::error_code ec, const char* what);

}  // namespace embody::server
