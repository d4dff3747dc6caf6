// Why each slot holds its bone (HumanoidMap::evidence) and what was looked for and not found
// (HumanoidMap::not_found): written by classify_full's steps from what their shape tests
// returned, then weighed once (the names' say, a confidence per slot). Internal to
// common/recognize.
#pragma once

#include <string>

#include <embody/avatar/humanoid.hpp>
#include <embody/recognize/rig_graph.hpp>

namespace embody::detail {

// A cue that chose the slot's bone: "name: ...", "chain: ...", "geometry: ...".
void chose(HumanoidMap& m, Slot s, std::string cue);
// A cue that spoke against it.
void disagreed(HumanoidMap& m, Slot s, std::string cue);
// Something looked for and not found, and where.
void looked_for(HumanoidMap& m, std::string what);

// The bone's name in quotes with its node index, for evidence lines.
std::string bone(const RigGraph& g, int n);

// Adds what the names say of every filled slot (their part, their side) and sets each slot's
// confidence from its cues, the side slots' scaled by their group's side confidence.
void weigh_evidence(const RigGraph& g, HumanoidMap& m);

}  // namespace embody::detail
