// Humanoid skeleton recognition: which node is which slot. Runs once per avatar file.
#pragma once

#include <string_view>

#include "humanoid.hpp"
#include "skeleton.hpp"

namespace embody {

enum class Strategy { seed, full };

// `seed`: the paper's rules as written (the baseline). `full`: names, structure and geometry.
// Never throws; a non-humanoid comes back with humanoid == false and a reason.
HumanoidMap classify(const Skeleton& skeleton, Strategy strategy = Strategy::full);

}  // namespace embody
