// Humanoid skeleton recognition: which node is which slot. Runs once per avatar file.
#pragma once

#include <string_view>

#include "humanoid.hpp"
#include "skeleton.hpp"

namespace embody {

// Names, structure and geometry (classifier_full.cpp; a complete VRM humanoid map in the file is
// used when it passes the same checks). Never throws; a non-humanoid comes back with
// humanoid == false and a reason. The seed rules it is measured against: classifier_seed.hpp.
HumanoidMap classify(const Skeleton& skeleton);

}  // namespace embody
