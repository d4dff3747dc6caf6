#include "net/origin_check.hpp"

namespace embody::server {

bool origin_allowed(std::string_view allowed, std::string_view origin) {
  if (allowed.empty() || origin.empty()) return true;
  size_t start = 0;
  while (start <= allowed.size()) {
    size_t end = allowed.find(',', start);
    if (end == std::string_view::npos) end = allowed.size();
    std::string_view item = allowed.substr(start, end - start);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    if (item == origin) return true;
    start = end + 1;
  }
  return false;
}

}  // namespace embody::server
