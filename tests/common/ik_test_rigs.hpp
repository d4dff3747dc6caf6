// Synthetic humanoid rigs for the IK tests, one per rig convention (T/A pose, bone roll,
// mirrored, rotated Z-up, centimetre units, missing optional slots), with the humanoid map
// filled by hand: the solver is what is under test, not the classifier.
#pragma once

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include <embody/avatar/humanoid.hpp>
#include <embody/avatar/math.hpp>
#include <embody/avatar/skeleton.hpp>

namespace embody::test {

struct RigOptions {
  bool a_pose = false;          // arms 45 degrees down instead of horizontal
  bool bone_roll = false;       // every joint gets a random rest rotation (positions unchanged)
  bool mirrored = false;        // wrapper scale -1 on X: names say left on the anatomical right
  bool z_up = false;            // armature authored Z-up, a wrapper rotates it to Y-up
  bool centimetres = false;     // armature in cm, a wrapper scales by 0.01
  bool no_shoulders = false, no_neck = false, no_toes = false, no_chest = false;
  // Arms that end at the forearm (no hand slot, no fingers): with an end tip at the wrist, or with
  // nothing after the forearm.
  bool no_hands = false, no_hand_tip = false;
  // With no_hands: thumb, index and middle chains hang straight from the forearm (low-poly rigs
  // whose palm is the forearm's mesh), their roots 0.55-0.57 along the arm, tips 0.07 further.
  bool fingers_on_forearm = false;
  float size = 1.0f;            // overall scale of the body
  unsigned seed = 1;
};

struct TestRig {
  Skeleton skeleton;
  HumanoidMap map;
};

inline TestRig make_test_rig(const RigOptions& o) {
  struct J {
    std::string name;
    int parent;
    vec3 pos;  // armature space before the wrapper, metres, T-pose, Y up, facing +Z, "L" = +X
    Slot slot;
    bool is_slot;
  };
  std::vector<J> js;
  auto add = [&](const std::string& n, int parent, vec3 p, Slot s, bool is_slot = true) {
    js.push_back({n, parent, p * o.size, s, is_slot});
    return static_cast<int>(js.size()) - 1;
  };
  int hips = add("Hips", -1, {0, 1.0f, 0}, Slot::hips);
  int spine = add("Spine", hips, {0, 1.1f, 0.01f}, Slot::spine);
  int chest = o.no_chest ? spine : add("Chest", spine, {0, 1.3f, 0.0f}, Slot::chest);
  int neck = o.no_neck ? chest : add("Neck", chest, {0, 1.5f, 0.0f}, Slot::neck);
  int head = add("Head", neck, {0, 1.6f, 0.02f}, Slot::head);
  add("HeadTop_End", head, {0, 1.8f, 0.02f}, Slot::head, false);
  for (int side = 0; side < 2; ++side) {
    const float sx = side == 0 ? 1.0f : -1.0f;
    const std::string n = side == 0 ? "Left" : "Right";
    const int o4 = side == 0 ? 0 : 4;
    int parent = chest;
    if (!o.no_shoulders) parent = add(n + "Shoulder", chest, {sx * 0.05f, 1.45f, 0}, slot_at(index(Slot::leftShoulder) + o4));
    vec3 sh(sx * 0.18f, 1.45f, 0);
    auto arm = [&](float along, float back) {
      // Along the arm from the shoulder; A-pose turns it 45 degrees down.
      float c = o.a_pose ? std::cos(0.785f) : 1.0f, s = o.a_pose ? std::sin(0.785f) : 0.0f;
      return sh + vec3(sx * along * c, -along * s, back);
    };
    int ua = add(n + "Arm", parent, sh, slot_at(index(Slot::leftUpperArm) + o4));
    int la = add(n + "ForeArm", ua, arm(0.28f, -0.01f), slot_at(index(Slot::leftLowerArm) + o4));
    if (o.no_hands) {
      if (o.fingers_on_forearm) {
        const Slot first[] = {Slot::leftThumb, Slot::leftIndex, Slot::leftMiddle};
        const float along[] = {0.55f, 0.57f, 0.57f}, back[] = {0.03f, 0.01f, -0.01f};
        for (int f = 0; f < 3; ++f) {
          int r = add(n + "Finger" + std::to_string(f) + "_1", la, arm(along[f], back[f]), slot_at(index(first[f]) + 5 * side));
          add(n + "Finger" + std::to_string(f) + "_2", r, arm(along[f] + 0.07f, back[f]), Slot::hips, false);
        }
      } else if (!o.no_hand_tip) {
        add(n + "ForeArm_End", la, arm(0.54f, 0.0f), Slot::hips, false);
      }
    } else {
    int ha = add(n + "Hand", la, arm(0.54f, 0.0f), slot_at(index(Slot::leftHand) + o4));
    int th = add(n + "HandThumb1", ha, arm(0.58f, 0.04f) + vec3(0, -0.01f, 0), slot_at(index(Slot::leftThumb) + 5 * side));
    add(n + "HandThumb2", th, arm(0.62f, 0.06f), Slot::hips, false);
    int ix = add(n + "HandIndex1", ha, arm(0.63f, 0.02f), slot_at(index(Slot::leftIndex) + 5 * side));
    add(n + "HandIndex2", ix, arm(0.68f, 0.02f), Slot::hips, false);
    int md = add(n + "HandMiddle1", ha, arm(0.64f, 0.0f), slot_at(index(Slot::leftMiddle) + 5 * side));
    add(n + "HandMiddle2", md, arm(0.69f, 0.0f), Slot::hips, false);
    }
    int ul = add(n + "UpLeg", hips, {sx * 0.1f, 0.95f, 0}, side == 0 ? Slot::leftUpperLeg : Slot::rightUpperLeg);
    int ll = add(n + "Leg", ul, {sx * 0.1f, 0.52f, 0.01f}, side == 0 ? Slot::leftLowerLeg : Slot::rightLowerLeg);
    int ft = add(n + "Foot", ll, {sx * 0.1f, 0.09f, -0.01f}, side == 0 ? Slot::leftFoot : Slot::rightFoot);
    if (!o.no_toes) {
      int to = add(n + "ToeBase", ft, {sx * 0.1f, 0.02f, 0.12f}, side == 0 ? Slot::leftToes : Slot::rightToes);
      add(n + "Toe_End", to, {sx * 0.1f, 0.02f, 0.2f}, Slot::hips, false);
    } else {
      add(n + "Foot_End", ft, {sx * 0.1f, 0.02f, 0.16f}, Slot::hips, false);
    }
  }

  // Wrapper: armature space -> world.
  mat4 wrapper(1.0f);
  float unit = o.centimetres ? 100.0f : 1.0f;  // armature units per metre
  if (o.centimetres) wrapper = glm::scale(mat4(1.0f), vec3(0.01f));
  if (o.z_up) wrapper = wrapper * glm::rotate(mat4(1.0f), -1.5707963f, vec3(1, 0, 0));  // Z-up armature
  if (o.mirrored) wrapper = glm::scale(mat4(1.0f), vec3(-1, 1, 1)) * wrapper;
  // Armature-space positions: Y-up data turned into Z-up for a Z-up armature.
  auto arm_pos = [&](vec3 p) {
    p *= unit;
    if (o.z_up) p = vec3(p.x, -p.z, p.y);  // inverse of the -90 degree X rotation
    return p;
  };

  TestRig r;
  Skeleton& sk = r.skeleton;
  sk.source = "synthetic";
  SkeletonNode root;
  root.name = "Armature";
  Transform wt = decompose(wrapper);
  root.rest = wt;
  root.rest_local = wrapper;
  sk.nodes.push_back(root);
  sk.roots.push_back(0);
  std::mt19937 rng(o.seed);
  std::normal_distribution<float> g(0.0f, 1.0f);
  std::vector<quat> world_rot(js.size());
  for (size_t i = 0; i < js.size(); ++i) {
    quat wr(1, 0, 0, 0);
    if (o.bone_roll) wr = glm::normalize(quat(g(rng), g(rng), g(rng), g(rng)));
    world_rot[i] = wr;  // armature-space rotation of the joint
    const J& j = js[i];
    SkeletonNode n;
    n.name = j.name;
    n.is_joint = true;
    int parent_node = j.parent >= 0 ? j.parent + 1 : 0;
    n.parent = parent_node;
    vec3 ppos = j.parent >= 0 ? arm_pos(js[j.parent].pos) : vec3(0.0f);
    quat prot = j.parent >= 0 ? world_rot[j.parent] : quat(1, 0, 0, 0);
    n.rest.translation = glm::inverse(prot) * (arm_pos(j.pos) - ppos);
    n.rest.rotation = glm::normalize(glm::inverse(prot) * wr);
    n.rest_local = n.rest.matrix();
    sk.nodes.push_back(n);
    sk.nodes[parent_node].children.push_back(static_cast<int>(sk.nodes.size()) - 1);
  }
  sk.update_world();
  for (size_t i = 1; i < sk.nodes.size(); ++i) sk.bounds.add(sk.nodes[i].world_position());
  sk.height = sk.bounds.size().y;

  HumanoidMap& m = r.map;
  m.humanoid = true;
  m.strategy = "test";
  for (size_t i = 0; i < js.size(); ++i) {
    if (!js[i].is_slot) continue;
    Slot s = js[i].slot;
    if (o.mirrored) s = mirror(s);  // the wrapper flips the named left to the anatomical right
    m.nodes[index(s)] = static_cast<int>(i) + 1;
  }
  m.forward = vec3(0, 0, 1);
  m.up = vec3(0, 1, 0);
  m.names_mirrored = o.mirrored;
  m.pose = o.a_pose ? "A" : "T";
  return r;
}

}  // namespace embody::test
