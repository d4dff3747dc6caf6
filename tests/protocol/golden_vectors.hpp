// The golden vectors file (protocol/golden/vectors.json), parsed once, for the tests that check
// the C++ codec against it (golden_test.cpp, snapshot_scan_test.cpp).
#pragma once

#include <fstream>
#include <stdexcept>

#include "golden_json.hpp"
#include "test_paths.hpp"

namespace embody::protocol::golden {

inline const json& vectors() {
  static const json doc = [] {
    const auto path = test::source_dir() / "protocol" / "golden" / "vectors.json";
    std::ifstream in(path);
    if (!in) throw std::runtime_error("cannot open " + path.string());
    return json::parse(in);
  }();
  return doc;
}

}  // namespace embody::protocol::golden
