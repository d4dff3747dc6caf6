// Humanoid skeleton recognition: which node is which slot. Runs once per avatar file.
#pragma once

#include <string_view>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

// Names, structure and geometry (common/recognize/classifier_full.cpp; a complete VRM humanoid map in the file is
// used when it passes the same checks). Never throws; a non-humanoid comes back with
// humanoid == false and a reason. The seed rules it is measured against: common/eval/seed_classifier.hpp.
HumanoidMap classify(const Skeleton& skeleton);

}  // namespace embody
