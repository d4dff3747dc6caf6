// `embody-avatar classify --explain`: why each slot holds its bone, in words an avatar author
// can act on (the cues that chose it and those that disagreed, the facing votes, what was looked
// for and not found).
#pragma once

#include <string>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody {

std::string explain_classification(const std::string& file, const Skeleton& sk, const HumanoidMap& m);

}  // namespace embody
