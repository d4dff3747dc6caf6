// spdlog set-up: human text or one JSON object per line.
#pragma once

#include <string>
#include <string_view>

namespace embody::server {

void setup_logging(const std::string& format, const std::string& level);

// What a log line may carry of a message whose parts a stranger chose (an upload's name, a file's
// bone names): for "json", the text as the inside of a JSON string (quotes, backslashes and
// control characters escaped); for "text", control characters as \n, \r, \t or \xHH, so that no
// message can start a line of its own.
std::string log_safe(std::string_view message, bool json);

}  // namespace embody::server
