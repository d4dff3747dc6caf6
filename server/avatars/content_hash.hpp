// SHA-256 of a file's bytes, as lowercase hex: an uploaded avatar's id is (a prefix of) its
// content's hash, so the same file uploaded twice is one avatar.
#pragma once

#include <optional>
#include <span>
#include <string>

namespace embody::server {

std::string sha256_hex(std::span<const unsigned char> bytes);

}  // namespace embody::server
