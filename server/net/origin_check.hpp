// Which browser origins may open a WebSocket. Non-browser clients send no Origin and pass.
#pragma once

#include <string>
#include <string_view>

namespace embody::server {

// `allowed` is the --allowed-origins list (comma-separated, exact matches such as
// "https://vr.example.org"); an empty list allows every origin.
bool origin_allowed(std::string_view allowed, std::string_view origin);

}  // namespace embody::server
