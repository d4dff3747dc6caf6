// The `seed` strategy (common/eval/seed_classifier.hpp): the rules of the skeleton-recognition paper the
// project started from as written (its section 3 and Table 1), weaknesses included, as the
// baseline the `full` strategy is measured against.
// Bone names are matched as case-insensitive substrings; sides come from names only; no
// geometry is used to find bones (pose and facing are reported as for every strategy).
#include <algorithm>
#include <cctype>
#include <string>
#include <vector>

#include <embody/recognize/body_geometry.hpp>
#include <embody/recognize/classifier_internal.hpp>
#include <embody/eval/seed_classifier.hpp>

namespace embody::detail {
namespace {

std::string lower(const std::string& s) {
  std::string out = s;
  for (auto& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool has(const std::string& name, std::initializer_list<const char*> words) {
  for (const char* w : words)
    if (name.find(w) != std::string::npos) return true;
  return false;
}

// "[lr]x" patterns of Table 1 for one side: the side marker (l or r, or the whole word left or
// right, which 3.1 names as the way sides are told apart: Mixamo's "LeftShoulder") then x.
bool has_side_pattern(const std::string& name, char lr, std::initializer_list<const char*> words) {
  const std::string marks[] = {std::string(1, lr), lr == 'l' ? "left" : "right"};
  for (const char* w : words)
    for (const auto& mark : marks)
      if (name.find(mark + w) != std::string::npos) return true;
  return false;
}

struct Seed {
  const Skeleton& sk;
  std::vector<std::string> names;  // lower case
  std::vector<char> member;
  HumanoidMap m;

  explicit Seed(const Skeleton& s) : sk(s) {
    bool any_joint = std::any_of(sk.nodes.begin(), sk.nodes.end(), [](const SkeletonNode& n) { return n.is_joint; });
    for (const auto& n : sk.nodes) {
      names.push_back(lower(n.name));
      member.push_back(any_joint ? n.is_joint : n.mesh < 0);
    }
  }

  // Child bones: the nearest bones below a node (nodes that are not bones are looked through).
  std::vector<int> children(int n) const {
    std::vector<int> out;
    std::vector<int> stack(sk.nodes[n].children.rbegin(), sk.nodes[n].children.rend());
    while (!stack.empty()) {
      int c = stack.back();
      stack.pop_back();
      if (member[c]) {
        out.push_back(c);
        continue;
      }
      for (auto it = sk.nodes[c].children.rbegin(); it != sk.nodes[c].children.rend(); ++it) stack.push_back(*it);
    }
    return out;
  }
  int first_child(int n) const {
    auto c = children(n);
    return c.empty() ? -1 : c[0];
  }

  // Sides by name (3.1): "left"/"right", else the [lr] patterns of the leg and arm rules.
  NameSide side(int n) const {
    const std::string& s = names[n];
    if (s.find("left") != std::string::npos) return NameSide::left;
    if (s.find("right") != std::string::npos) return NameSide::right;
    for (char lr : {'l', 'r'})
      if (has_side_pattern(s, lr, {"leg", "_", "thigh", "hip", "shoulder", "clavicle", "collar", "arm"}) ||
          s.find(std::string(" ") + lr + " ") != std::string::npos)
        return lr == 'l' ? NameSide::left : NameSide::right;
    return NameSide::none;
  }

  // 3.1.1 Pelvis: at least three child bones, and a name with pelvis, hip, spine or root.
  bool pelvis_candidate(int n) const {
    return member[n] && children(n).size() >= 3 && has(names[n], {"pelvis", "hip", "spine", "root"});
  }

  // 3.1.2 Hips and legs. Returns false when the bone is no leg candidate.
  bool leg_candidate(int n) const {
    const std::string& s = names[n];
    return has(s, {"right", "left"}) || has_side_pattern(s, 'l', {"leg", "_", "thigh", "hip"}) ||
           has_side_pattern(s, 'r', {"leg", "_", "thigh", "hip"}) || s.find(" l ") != std::string::npos ||
           s.find(" r ") != std::string::npos;
  }

  bool take_leg(int n) {
    auto kids = children(n);
    if (kids.empty()) return false;                                 // no children: ignored
    if (kids.size() == 1 && children(kids[0]).empty()) return false;  // a holster on a hip
    NameSide sd = side(n);
    if (sd == NameSide::none) return false;
    bool left = sd == NameSide::left;
    int thigh = -1, calf = -1, foot = -1;
    if (has(names[n], {"leg", "thigh"})) {
      thigh = n;
    } else if (kids.size() == 1 && children(kids[0]).size() == 1 && children(children(kids[0])[0]).empty()) {
      thigh = kids[0];  // a footless leg: hip - thigh - calf
    } else {
      thigh = kids[0];  // a hip; its first child is the leg
    }
    calf = first_child(thigh);
    if (calf >= 0) foot = first_child(calf);
    if (thigh < 0 || calf < 0) return false;
    m.nodes[index(left ? Slot::leftUpperLeg : Slot::rightUpperLeg)] = thigh;
    m.nodes[index(left ? Slot::leftLowerLeg : Slot::rightLowerLeg)] = calf;
    m.nodes[index(left ? Slot::leftFoot : Slot::rightFoot)] = foot;
    return true;
  }

  // 3.1.3 Chest: at least three children named neck/head, or having children and named
  // shoulder/clavicle/collar/arm.
  bool chest_candidate(int n) const {
    auto kids = children(n);
    if (kids.size() < 3) return false;
    int ok = 0;
    for (int c : kids)
      ok += has(names[c], {"neck", "head"}) ||
            (!children(c).empty() && has(names[c], {"shoulder", "clavicle", "collar", "arm"}));
    return ok >= 3;
  }

  // 3.1.4 Neck: neck or head, or collar that is not collarbone, lcollar or rcollar.
  bool neck_candidate(int n) const {
    const std::string& s = names[n];
    if (has(s, {"neck", "head"})) return true;
    return s.find("collar") != std::string::npos && s.find("bone") == std::string::npos &&
           s.find("lcollar") == std::string::npos && s.find("rcollar") == std::string::npos;
  }

  // 3.1.5 Arms: shoulder -> first child upper arm -> its child forearm -> its child hand; fingers
  // by name when the hand has five children.
  bool arm_candidate(int n) const {
    const std::string& s = names[n];
    for (char lr : {'l', 'r'})
      if (has_side_pattern(s, lr, {"shoulder", "clavicle", "collar", "arm", "_"})) return true;
    return s.find(" l ") != std::string::npos || s.find(" r ") != std::string::npos;
  }

  void take_arm(int shoulder) {
    NameSide sd = side(shoulder);
    if (sd == NameSide::none) return;
    bool left = sd == NameSide::left;
    int upper = first_child(shoulder);
    int lower = upper >= 0 ? first_child(upper) : -1;
    int hand = lower >= 0 ? first_child(lower) : -1;
    m.nodes[index(left ? Slot::leftShoulder : Slot::rightShoulder)] = shoulder;
    m.nodes[index(left ? Slot::leftUpperArm : Slot::rightUpperArm)] = upper;
    m.nodes[index(left ? Slot::leftLowerArm : Slot::rightLowerArm)] = lower;
    m.nodes[index(left ? Slot::leftHand : Slot::rightHand)] = hand;
    if (hand < 0) return;
    auto fingers = children(hand);
    if (fingers.size() != 5) return;
    const Slot base = left ? Slot::leftThumb : Slot::rightThumb;
    for (int f : fingers) {
      const std::string& s = names[f];
      int k = s.find("thumb") != std::string::npos                                               ? 0
              : (s.find("index") != std::string::npos || s.find("point") != std::string::npos) ? 1
              : s.find("middle") != std::string::npos                                          ? 2
              : s.find("ring") != std::string::npos                                            ? 3
              : (s.find("pink") != std::string::npos || s.find("little") != std::string::npos) ? 4
                                                                                                : -1;
      if (k >= 0) m.nodes[index(base) + k] = f;
    }
  }

  // The chest's (or a neck's) children: neck and head, then arms.
  void take_neck_and_arms(int chest) {
    m.nodes[index(Slot::chest)] = chest;
    for (int c : children(chest)) {
      if (neck_candidate(c)) {
        m.nodes[index(Slot::neck)] = c;
        m.nodes[index(Slot::head)] = first_child(c);
        // Arms grow out of the neck (or face bones): processed like a chest, spine continues.
        if (names[c].find("head") == std::string::npos && children(c).size() > 2)
          for (int a : children(c))
            if (arm_candidate(a)) take_arm(a);
      } else if (arm_candidate(c)) {
        take_arm(c);
      }
    }
  }

  // Spine bones processed recursively until a chest is found.
  bool take_spine(int n, int depth) {
    if (depth > 64) return false;
    if (chest_candidate(n)) {
      take_neck_and_arms(n);
      return true;
    }
    for (int c : children(n))
      if (!children(c).empty() && take_spine(c, depth + 1)) return true;
    return false;
  }

  void run() {
    // Traverse from the root: the first pelvis candidate, or an intermediate child of it that
    // is a candidate too.
    int pelvis = -1;
    std::vector<int> stack(sk.roots.rbegin(), sk.roots.rend());
    if (stack.empty())
      for (size_t i = 0; i < sk.nodes.size(); ++i)
        if (sk.nodes[i].parent < 0) stack.push_back(static_cast<int>(i));
    while (!stack.empty() && pelvis < 0) {
      int n = stack.back();
      stack.pop_back();
      if (pelvis_candidate(n)) {
        pelvis = n;
        for (bool moved = true; moved;) {
          moved = false;
          for (int c : children(pelvis))
            if (pelvis_candidate(c)) {
              pelvis = c;
              moved = true;
              break;
            }
        }
        break;
      }
      for (auto it = sk.nodes[n].children.rbegin(); it != sk.nodes[n].children.rend(); ++it) stack.push_back(*it);
    }
    if (pelvis < 0) return;
    m.nodes[index(Slot::hips)] = pelvis;
    // Pelvis children: legs first by name; the spine is "spine"/"body", or what is not a leg and
    // has children.
    std::vector<int> rest;
    for (int c : children(pelvis)) {
      if (leg_candidate(c) && take_leg(c)) continue;
      rest.push_back(c);
    }
    std::stable_sort(rest.begin(), rest.end(), [&](int a, int b) {
      return has(names[a], {"spine", "body"}) && !has(names[b], {"spine", "body"});
    });
    for (int c : rest) {
      if (children(c).empty()) continue;
      if (take_spine(c, 0)) {
        m.nodes[index(Slot::spine)] = c;
        break;
      }
    }
  }
};

}  // namespace

HumanoidMap classify_seed(const Skeleton& sk);

}  // namespace embody::detail

namespace embody {

HumanoidMap classify(const Skeleton& skeleton, Strategy strategy) {
  if (strategy == Strategy::full) return classify(skeleton);
  HumanoidMap m = detail::classify_seed(skeleton);
  detail::add_file_warnings(skeleton, m);
  return m;
}

}  // namespace embody

namespace embody::detail {

HumanoidMap classify_seed(const Skeleton& sk) {
  Seed seed(sk);
  seed.m.strategy = "seed";
  if (!sk.nodes.empty()) seed.run();
  HumanoidMap m = seed.m;
  // The seed baseline keeps the rule it was written with: a hand on each arm (the `full` strategy
  // lets an arm end at its forearm, is_required).
  std::string missing;
  for (size_t i = 0; i < kSlotCount; ++i) {
    Slot s = slot_at(i);
    if ((is_required(s) || s == Slot::leftHand || s == Slot::rightHand) && !m.has(s))
      missing += (missing.empty() ? "" : ", ") + std::string(slot_name(s));
  }
  if (!missing.empty()) {
    m.humanoid = false;
    m.reason = "not recognised by the seed rules: no " + missing;
    m.nodes.fill(-1);
    return m;
  }
  m.humanoid = true;
  RigGraph g(sk);
  BodyFrame f = body_frame(g, m);
  m.up = f.up;
  m.forward = f.forward;
  m.pose = rest_pose(g, f, m);
  return m;
}

}  // namespace embody::detail
