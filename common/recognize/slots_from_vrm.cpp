// The VRM humanoid map of a file as slots. The full classifier checks it geometrically before use.
#include <string>
#include <utility>

#include <embody/recognize/classifier_internal.hpp>

namespace embody::detail {

std::optional<HumanoidMap> slots_from_vrm(const Skeleton& skeleton) {
  if (!skeleton.vrm || skeleton.vrm->bones.empty()) return std::nullopt;
  const auto& bones = skeleton.vrm->bones;
  const int node_count = static_cast<int>(skeleton.nodes.size());
  auto get = [&](const std::string& name) {
    auto it = bones.find(name);
    return it != bones.end() && it->second >= 0 && it->second < node_count ? it->second : -1;
  };
  HumanoidMap m;
  for (size_t i = 0; i < kBodySlotCount; ++i) {
    Slot s = slot_at(i);
    m.nodes[i] = get(std::string(slot_name(s)));
  }
  // chest: the bone the neck and the arms hang from, VRM's upperChest when it has one.
  if (int upper = get("upperChest"); upper >= 0) m.nodes[index(Slot::chest)] = upper;
  if (m.node(Slot::chest) < 0) m.nodes[index(Slot::chest)] = m.node(Slot::spine);
  // Fingers: the first bone; a VRM 1.0 thumb starts at its metacarpal, a 0.x thumb at "proximal".
  const std::pair<Slot, const char*> fingers[] = {
      {Slot::leftThumb, "leftThumb"},   {Slot::leftIndex, "leftIndex"},   {Slot::leftMiddle, "leftMiddle"},
      {Slot::leftRing, "leftRing"},     {Slot::leftLittle, "leftLittle"}, {Slot::rightThumb, "rightThumb"},
      {Slot::rightIndex, "rightIndex"}, {Slot::rightMiddle, "rightMiddle"}, {Slot::rightRing, "rightRing"},
      {Slot::rightLittle, "rightLittle"}};
  for (auto [slot, base] : fingers) {
    std::string b = base;
    int n = get(b + "Metacarpal");
    if (n < 0) n = get(b + "Proximal");
    m.nodes[index(slot)] = n;
  }
  return m;
}

}  // namespace embody::detail
