// spdlog set-up: human text or one JSON object per line.
#pragma once

#include <string>

namespace embody::server {

void setup_logging(const std::string& format, const std::string& level);

}  // namespace embody::server
