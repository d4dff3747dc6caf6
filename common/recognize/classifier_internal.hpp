// Pieces of the classifier shared by its source files (not part of the public interface).
#pragma once

#include <optional>

#include <embody/recognize/classifier.hpp>
#include <embody/recognize/rig_graph.hpp>

namespace embody::detail {

HumanoidMap classify_full(const Skeleton& skeleton);

// The slots a VRM humanoid map states (as the file says, sides not yet checked); nullopt without
// a VRM map.
std::optional<HumanoidMap> slots_from_vrm(const Skeleton& skeleton);

// The missing required slots, comma separated ("" when none is missing).
std::string missing_required(const HumanoidMap& m);

// Size warning, pose warning: what every strategy reports about the file.
void add_file_warnings(const Skeleton& skeleton, HumanoidMap& m);

}  // namespace embody::detail
