// Maps request targets to files under a root folder without ever leaving it.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace embody::server {

// Decodes %XX escapes; nullopt on a malformed escape or an encoded NUL.
std::optional<std::string> percent_decode(std::string_view s);

// The file under `root` that `relative` (already percent-decoded, '/'-separated, no query) names,
// or nullopt when it would escape the root (.., absolute parts, backslashes, NUL, symlinks that
// lead outside) or is not a regular file. "" and directories map to their index.html.
std::optional<std::filesystem::path> resolve_under(const std::filesystem::path& root, std::string_view relative);

std::string_view mime_type(const std::filesystem::path& file);

}  // namespace embody::server
