// The full solver: body yaw, torso and spine, clavicles, arms, hands, planted feet and legs.
#include <embody/ik/solver.hpp>


#include <algorithm>
#include <cmath>

#include <embody/ik/work_pose.hpp>
#include <embody/ik/two_bone.hpp>

namespace embody {
namespace ik {

namespace {

// Every tuning constant in one place (angles in radians, times in seconds, lengths relative).
struct Tuning {
  float yaw_dead_zone = 0.35f;        // body keeps its heading while the head turns this much
  float yaw_follow_rate = 8.0f;       // 1/s, catching up past the dead zone
  float yaw_recentre_rate = 0.6f;     // 1/s, slow drift back under the head inside the zone
  float yaw_max_twist = 1.0f;         // body never further than this from the head's heading
  float hand_yaw_bias = 0.35f;        // share of the hands' heading in the body's heading
  float hand_yaw_bias_max = 0.5f;
  float crouch_share_level = 0.85f;   // of a head drop taken by the knees, head level
  float crouch_share_looking_down = 0.4f;  // ... looking at the floor (the rest is a stoop)
  float stoop_pitch_start = 0.15f;    // radians of head pitch
  float stoop_pitch_full = 0.9f;
  float stoop_min_drop = 0.15f;       // of the torso length
  float lean_max = 1.4f;
  std::array<float, 4> lean_share{0.55f, 0.8f, 1.0f, 1.0f};   // hips, spine, chest, neck
  std::array<float, 4> twist_share{0.0f, 0.3f, 0.65f, 0.85f};
  std::array<float, 4> hand_twist_share{0.2f, 0.4f, 1.0f, 1.0f};  // hips, spine, chest, neck
  float hand_twist_gain = 0.25f;      // share of the hands' forward offset the shoulders take
  float hand_twist_max = 0.5f;        // radians
  float hand_twist_walk_start = 0.3f, hand_twist_walk_full = 0.7f;  // m/s: walking, the arms swing and the chest stays
  float neck_share = 0.5f;            // neck's part of the head's rotation relative to the chest
  float neutral_gaze_pitch = 0.22f;   // radians below the horizon where the neck is straight
  float clavicle_start = 0.75f;       // reach (of arm length) where clavicles start to help
  float clavicle_max = 0.45f;         // radians
  float clavicle_drop = 0.15f;        // share of a downward reach the clavicle follows
  float clavicle_share_beyond = 0.8f; // of the turn toward a target beyond the stretched arm's reach
  float clavicle_max_beyond = 1.0f;   // radians
  float arm_soft = 0.015f;
  float leg_soft = 0.02f;
  float pole_smoothing = 0.04f;       // seconds
  float pole_chest_weight = 0.35f;
  float forearm_twist = 0.5f;
  float step_threshold = 0.45f;      // of leg length, standing: a foot this far from its place steps
  float balance_margin = 0.2f;        // of leg length: the weight this far outside the feet is a step
  float step_threshold_per_speed = 0.3f;  // seconds: moving, feet stay planted this much longer
  float step_turn = 0.8f;             // radians
  float step_time = 0.45f;            // swing duration standing, shorter when walking fast
  float step_time_per_speed = 0.1f;
  float step_time_min = 0.3f;
  float step_lift = 0.1f;             // of leg length
  float step_lead = 0.29f;            // seconds of velocity the foot lands ahead of the body
  float max_lead = 0.5f;              // of leg length
  float walk_narrowing = 0.5f;        // share of the stance width lost when walking
  float walk_speed = 1.0f;            // m/s where the narrowing is complete
  float sway_min_speed = 0.6f;        // m/s: gait sway only read while walking
  float sway_min_velocity = 0.03f;    // m/s sideways
  float sway_smoothing = 0.04f;
  float bob_min_period = 0.25f;       // seconds between the head's low points while walking
  float bob_max_period = 1.0f;
  float bob_swing_share = 0.85f;      // of the bob period a foot is in the air
  float walk_step_time_max = 0.6f;    // seconds
  float aim_smoothing = 0.05f;        // seconds: a swinging foot's landing follows the body
  float bob_min_drop = 0.012f;        // of leg length: the head's drop into a low point
  float swing_keep = 0.5f;            // a foot this far into its swing at the head's low point keeps swinging
  float land_time = 0.06f;            // seconds: a late foot lands within this
  float support_head_share = 0.3f;    // feet under hips + this share of the hips->head offset
  float velocity_smoothing = 0.25f;
  std::array<float, 3> reach_lean_keep{0.6f, 0.3f, 0.0f};  // leans tried when a controller is out of reach
  float reach_lean_smoothing = 0.15f;  // seconds
};
constexpr Tuning kT{};

vec3 horizontal(vec3 v) {
  v.y = 0.0f;
  return v;
}

// The arm's length factor this tick: the calibrated fit, lengthened (up to kArmStretchMax) while
// the target at `distance` from the shoulder joint lies beyond the fitted arm's reach, shortened
// (down to kArmStretchMin) while it lies nearer than the folded arm reaches, so that the hand
// stays on the controller. `upper`, `fore`: the unstretched bones. The soft reach keeps the target
// exactly up to (1 - arm_soft) of the length: the stretch keeps it inside that.
float arm_stretch_for(float distance, float upper, float fore, float fit) {
  const float reach = (1.0f - kT.arm_soft) * (upper + fore);
  const float folded = std::abs(upper - fore) * 1.01f;
  if (!(reach > 0.0f)) return fit;
  if (distance > reach * fit) return std::min(kArmStretchMax, distance / reach * 1.0001f);
  if (distance < folded * fit) return std::max(kArmStretchMin, distance / folded);
  return fit;
}

void solve_arm(const IkRig& rig, WorkPose& w, int side, const HandTarget& target, IkState::Hand& hs, float dt) {
  const size_t sh = side_index(Slot::leftShoulder, side), ua = side_index(Slot::leftUpperArm, side),
               la = side_index(Slot::leftLowerArm, side), ha = side_index(Slot::leftHand, side);
  const float upper = rig.sides[side].upper_arm * w.scale, fore = rig.sides[side].forearm * w.scale;
  float a = upper * hs.arm_fit, b = fore * hs.arm_fit;
  const quat d_hand = quat_normalize(quat_mul(target.rotation, conj(yaw_qmul(w.yaw, rig.sides[side].hand_frame))));
  const int chest = rig.slots.parent[rig.slots.node[sh] >= 0 ? sh : ua];
  const quat d_chest = chest >= 0 ? w.d[chest] : quat(1, 0, 0, 0);
  const vec3 out_side = yaw_rotate(w.yaw, vec3(side == 0 ? -1.0f : 1.0f, 0, 0));

  // 1. Clavicle: raised / pulled toward far targets.
  if (rig.slots.node[sh] >= 0) {
    inherit(rig, w, sh);
    place(rig, w, sh);
    vec3 u0 = w.p[sh] + quat_rotate(w.d[sh], rest_offset(rig, w, ua));
    float reach = glm::length(target.position - u0) / (a + b);
    float k = std::clamp((reach - kT.clavicle_start) / 0.5f, 0.0f, 1.0f);
    if (k > 0.0f) {
      vec3 from = u0 - w.p[sh], to = target.position - w.p[sh];
      // Clavicles lift and pull forward for a reach; they hardly drop for a low one (the arm
      // hangs from the shoulder) unless the hand is out of the arm's reach.
      const float drop = kT.clavicle_drop + (1.0f - kT.clavicle_drop) * std::clamp((reach - 0.95f) / 0.15f, 0.0f, 1.0f);
      if (to.y < from.y) to.y = from.y + drop * (to.y - from.y);
      if (glm::length(from) > 1e-6f && glm::length(to) > 1e-6f) {
        quat q = rotation_between(glm::normalize(from), glm::normalize(to));
        float angle = 2.0f * std::acos(std::clamp(std::abs(q.w), 0.0f, 1.0f));
        // Beyond what the fully stretched arm reaches (a short-armed avatar reaching overhead)
        // the clavicle takes more of the way.
        const float beyond = std::clamp((reach * (a + b) / (upper + fore) / kArmStretchMax - (1.0f - kT.arm_soft)) / 0.1f, 0.0f, 1.0f);
        const float share = 0.3f + (kT.clavicle_share_beyond - 0.3f) * beyond;
        const float most = kT.clavicle_max + (kT.clavicle_max_beyond - kT.clavicle_max) * beyond;
        float want = std::min(angle * share * k, most * k);
        if (angle > 1e-5f) w.d[sh] = quat_normalize(quat_mul(nlerp(quat(1, 0, 0, 0), q, want / angle), w.d[sh]));
      }
    }
  }
  inherit(rig, w, ua);
  place(rig, w, ua);
  const vec3 u = w.p[ua];

  // 2. The arm's length: calibrated, stretched toward a controller beyond its reach.
  const float stretch = arm_stretch_for(glm::length(target.position - u), upper, fore, hs.arm_fit);
  a = upper * stretch;
  b = fore * stretch;
  w.arm_stretch[side] = stretch;

  // 3. Elbow pole: the forearm continuing the hand (wrist neutral), plus down-and-back in chest
  //    space; smoothed over time.
  const vec3 f0 = yaw_rotate(w.yaw, rig.slots.bone_dir[la]);  // the rest forearm, placed
  const vec3 elbow_from_hand = target.position - quat_rotate(d_hand, f0) * b;
  vec3 chest_pole = quat_rotate(d_chest, yaw_rotate(w.yaw, glm::normalize(vec3(side == 0 ? -0.3f : 0.3f, -1.0f, 0.5f))));
  vec3 hand_pole = elbow_from_hand - u;
  float hl = glm::length(hand_pole);
  vec3 pole = (hl > 1e-6f ? hand_pole / hl : chest_pole) + kT.pole_chest_weight * chest_pole;
  vec3 dir = target.position - u;
  float dl = glm::length(dir);
  dir = dl > 1e-7f ? dir / dl : vec3(0, -1, 0);
  pole -= dir * glm::dot(pole, dir);
  if (glm::dot(pole, pole) < 1e-10f) pole = chest_pole - dir * glm::dot(chest_pole, dir);
  if (glm::dot(pole, pole) < 1e-10f) pole = any_perpendicular(dir);
  pole = glm::normalize(pole);
  if (glm::dot(hs.pole, hs.pole) < 0.5f) {
    hs.pole = pole;
  } else {
    float alpha = filter_gain(dt, kT.pole_smoothing);
    vec3 p = glm::mix(hs.pole, pole, alpha);
    hs.pole = glm::dot(p, p) > 1e-8f ? glm::normalize(p) : pole;
  }

  // 4. Two bones with the arm's lengths.
  TwoBoneResult r = solve_two_bone(u, target.position, a, b, hs.pole, out_side, kT.arm_soft);
  const vec3 hinge0 = yaw_rotate(w.yaw, rig.sides[side].elbow_hinge);
  const vec3 upper_dir = (r.mid - u) / a, lower_dir = (r.end - r.mid) / b;
  w.d[ua] = align_frames(yaw_rotate(w.yaw, rig.slots.bone_dir[ua]), hinge0, upper_dir, r.hinge);
  quat d_lower = rig.sides[side].arm_planar ? turn_about_hinge(w.d[ua], f0, lower_dir, r.hinge)
                                       : align_frames(f0, hinge0, lower_dir, r.hinge);
  // Forearm takes part of the hand's twist about the forearm axis.
  quat rel = quat_mul(conj(d_lower), d_hand);
  quat tw = twist_about(rel, f0);
  w.d[la] = quat_normalize(quat_mul(d_lower, nlerp(quat(1, 0, 0, 0), tw, kT.forearm_twist)));
  w.p[la] = r.mid;
  // 5. Hand: the controller's orientation through the hand's own axes.
  w.d[ha] = d_hand;
  w.p[ha] = r.end;
}

// ---- the feet (update_feet's steps) -----------------------------------------------------------

// The gait's inputs this tick: the legs, the body's travel and where each ankle should stand.
struct Gait {
  float leg = 0.0f;             // average leg length (hip joint to ankle), metres
  vec3 vel{0.0f};               // the body's horizontal travel, m/s
  float speed = 0.0f;
  std::array<vec3, 2> desired;  // each ankle's place under the body now

  // Where a foot should land, relative to its place: ahead of where the body will be after
  // `seconds`, never further than max_lead.
  vec3 lead(float seconds) const {
    vec3 lead = vel * seconds;
    float ll = glm::length(lead);
    return ll > kT.max_lead * leg ? lead * (kT.max_lead * leg / ll) : lead;
  }
};

// Gait narrows the base of support: feet under the hip joints standing, near the midline walking;
// the support sits under the hips, a little toward the head (a lean carries the weight along).
Gait gait_now(const IkRig& rig, const WorkPose& w, const vec3& head, const IkState& st) {
  const size_t hips = index(Slot::hips);
  Gait g;
  g.leg = 0.5f * (rig.sides[0].thigh + rig.sides[0].shin + rig.sides[1].thigh + rig.sides[1].shin) * w.scale;
  g.vel = horizontal(st.body_velocity);
  g.speed = glm::length(g.vel);
  const float width = 1.0f - kT.walk_narrowing * std::clamp(g.speed / kT.walk_speed, 0.0f, 1.0f);
  vec3 support = horizontal(w.p[hips]) + kT.support_head_share * horizontal(head - w.p[hips]);
  for (int s = 0; s < 2; ++s) {
    vec3 stance = rig.sides[s].stance * w.scale;
    stance.x *= width;
    g.desired[s] = support + yaw_rotate(w.yaw, stance);
    g.desired[s].y = rig.sides[s].ankle_height * w.scale;
  }
  return g;
}

// The first solve: both feet stand where they should, facing the body.
void plant_feet(const Gait& g, float body_yaw, IkState& st) {
  for (int s = 0; s < 2; ++s) {
    st.feet[s].planted = g.desired[s];
    st.feet[s].planted_yaw = body_yaw;
    st.feet[s].step_t = 1.0f;
  }
}

// Gait clock: walking, the head is lowest when a foot lands and the other lifts. A low point is
// one the head dropped to from its last high (a wobble at the top is none); the time between low
// points is the bob period (0 when the head has not bobbed for a while). True at a low point.
bool read_head_bob(IkState& st, const vec3& head, float leg, float dt) {
  const float vy = st.head_velocity.y;
  st.head_y_peak = std::max(st.head_y_peak, head.y);
  const bool bob_low = st.head_vy_prev < 0.0f && vy >= 0.0f && st.since_bob > kT.bob_min_period &&
                       st.head_y_peak - head.y > kT.bob_min_drop * leg;
  if (bob_low) st.head_y_peak = head.y;
  st.head_vy_prev = vy;
  st.since_bob += dt;
  if (bob_low) {
    if (st.since_bob < kT.bob_max_period)
      st.bob_period = st.bob_period > 0.0f ? 0.5f * (st.bob_period + st.since_bob) : st.since_bob;
    st.since_bob = 0.0f;
  }
  if (st.since_bob > kT.bob_max_period) st.bob_period = 0.0f;
  return bob_low;
}

// Foot `pick` leaves where it stands for `to`, `step_t` of the way into a swing of `duration`.
void begin_step(IkState& st, int pick, const vec3& to, float body_yaw, float step_t, float duration) {
  auto& f = st.feet[pick];
  f.from = f.planted;
  f.from_yaw = f.planted_yaw;
  f.to = to;
  f.to_yaw = body_yaw;
  f.step_t = step_t;
  f.duration = duration;
  st.last_step = pick;
}

// The head's low point, walking: a foot that has just lifted is the one that should be in the air
// (a swing begun before the gait was known takes the walking swing time); one late in its swing
// lands quickly (never a jump). True when a foot is still early in its swing.
bool time_swings_to_low_point(IkState& st, float step_time) {
  bool swinging = false;
  for (auto& f : st.feet) {
    if (f.step_t >= 1.0f) continue;
    if (f.step_t < kT.swing_keep) {
      swinging = true;
      f.duration = std::max(f.duration, step_time);
    } else {
      f.duration = std::min(f.duration, kT.land_time / std::max(1e-3f, 1.0f - f.step_t));
    }
  }
  return swinging;
}

// ... and when none is, the foot further behind lifts. The low point is seen late (the head's
// velocity is smoothed): the swing starts that far on.
void lift_trailing_foot(const Gait& g, float body_yaw, float step_time, IkState& st) {
  int pick = glm::dot(st.feet[0].planted - g.desired[0], g.vel) < glm::dot(st.feet[1].planted - g.desired[1], g.vel) ? 0 : 1;
  if (st.feet[pick].step_t < 1.0f) pick = 1 - pick;
  if (st.feet[pick].step_t >= 1.0f)
    begin_step(st, pick, g.desired[pick] + g.lead(step_time + kT.step_lead), body_yaw,
               std::min(0.5f, kT.sway_smoothing / step_time), step_time);
}

// Swinging feet move on (lifted in an arc, the landing re-aimed as the body keeps moving). True
// while one is still in the air.
bool advance_swings(const Gait& g, float body_yaw, float dt, IkState& st) {
  bool stepping = false;
  for (int s = 0; s < 2; ++s) {
    auto& f = st.feet[s];
    if (f.step_t < 1.0f) {
      f.step_t = std::min(1.0f, f.step_t + dt / f.duration);
      vec3 aim = g.desired[s] + g.lead(f.duration * (1.0f - f.step_t) + kT.step_lead);
      f.to = glm::mix(f.to, aim, filter_gain(dt, kT.aim_smoothing));
      f.to_yaw = f.to_yaw + wrap_angle(body_yaw - f.to_yaw) * filter_gain(dt, kT.aim_smoothing);
      float e = smootherstep01(f.step_t);
      // The foot leaves the floor and meets it steeply (sin^1.5; sin^2 lingered within 2 cm of
      // the floor for 15% of the swing while already moving: foot skating).
      const float arc = std::max(0.0f, std::sin(kPi * f.step_t));  // sin(pi) rounds below 0
      const float lift = arc * std::sqrt(arc);
      f.planted = glm::mix(f.from, f.to, e);
      f.planted.y = glm::mix(f.from.y, f.to.y, e) + kT.step_lift * g.leg * lift;
      f.planted_yaw = f.from_yaw + wrap_angle(f.to_yaw - f.from_yaw) * e;
      if (f.step_t < 1.0f) stepping = true;
    }
  }
  return stepping;
}

// The body's weight leaves the base of support: the segment between the ankles, widened by a
// margin (more when moving).
bool off_balance(const Gait& g, const IkState& st) {
  const vec3 c = horizontal(0.5f * (g.desired[0] + g.desired[1]));
  const vec3 a = horizontal(st.feet[0].planted), ab = horizontal(st.feet[1].planted) - a;
  const float ll = glm::dot(ab, ab);
  const float t = ll > 1e-8f ? std::clamp(glm::dot(c - a, ab) / ll, 0.0f, 1.0f) : 0.0f;
  return glm::length(c - (a + t * ab)) > kT.balance_margin * g.leg + kT.step_threshold_per_speed * g.speed;
}

// How much foot `s` wants to step (1 and more: it steps): far from its place (off balance, any
// distance counts more), turned far from the body, its leg overstretched; the foot that did not
// step last a little more; walking, the foot the head sways toward bears the weight and stays.
float step_urge(const IkRig& rig, const WorkPose& w, const Gait& g, const IkState& st, int s, float body_yaw,
                float threshold, bool off) {
  const auto& f = st.feet[s];
  const float away = glm::length(horizontal(f.planted - g.desired[s])) / threshold;
  float e = off ? std::max(away, 1.0f) * (0.5f + away) : away;
  e = std::max(e, std::abs(wrap_angle(f.planted_yaw - body_yaw)) / kT.step_turn);
  const float reach = (rig.sides[s].thigh + rig.sides[s].shin) * w.scale;
  if (glm::length(f.planted - w.p[side_index(Slot::leftUpperLeg, s)]) > 1.05f * reach) e = std::max(e, 1.0f);
  if (s != st.last_step) e *= 1.15f;  // alternate feet when both want to go
  if (g.speed > kT.sway_min_speed) {
    const float toward = glm::dot(st.head_velocity, yaw_rotate(w.yaw, vec3(s == 0 ? -1.0f : 1.0f, 0, 0)));
    if (toward > kT.sway_min_velocity) e *= 0.5f;
  }
  return e;
}

// Standing, a step is taken when the body's weight leaves the base of support (a sway or a lean
// over one foot is no step), or a foot is far from where it should be, turned far from the body or
// its leg is overstretched: the foot that wants it most steps. Moving, a foot stays planted longer
// (it lands ahead and is left behind).
void step_if_needed(const IkRig& rig, const WorkPose& w, const Gait& g, float body_yaw, float step_time, IkState& st) {
  const float threshold = kT.step_threshold * g.leg + kT.step_threshold_per_speed * g.speed;
  const bool off = off_balance(g, st);
  int pick = -1;
  float worst = 0.0f;
  for (int s = 0; s < 2; ++s) {
    const float e = step_urge(rig, w, g, st, s, body_yaw, threshold, off);
    if (e > worst) {
      worst = e;
      pick = s;
    }
  }
  if (pick < 0 || worst < 1.0f) return;
  begin_step(st, pick, g.desired[pick] + g.lead(step_time + kT.step_lead), body_yaw, 0.0f, step_time);
}

// Planted feet, and the steps between: walking, the head's bob times the steps; standing, balance
// and comfort do.
void update_feet(const IkRig& rig, const WorkPose& w, const vec3& head, float body_yaw, IkState& st, float dt) {
  const Gait g = gait_now(rig, w, head, st);
  if (!st.initialised) {
    plant_feet(g, body_yaw, st);
    return;
  }
  float step_time = std::max(kT.step_time_min, kT.step_time - kT.step_time_per_speed * g.speed);
  const bool bob_low = read_head_bob(st, head, g.leg, dt);
  const bool walking = g.speed > kT.sway_min_speed && st.bob_period > 0.0f;
  if (walking) step_time = std::clamp(kT.bob_swing_share * st.bob_period, kT.step_time_min, kT.walk_step_time_max);
  // Walking, at the head's low point one foot lands and the other lifts.
  if (walking && bob_low && !time_swings_to_low_point(st, step_time)) lift_trailing_foot(g, body_yaw, step_time, st);
  const bool stepping = advance_swings(g, body_yaw, dt, st);
  if (stepping || walking) return;
  step_if_needed(rig, w, g, body_yaw, step_time, st);
}

void solve_leg(const IkRig& rig, WorkPose& w, int side, const IkState::Foot& foot) {
  const size_t ul = side_index(Slot::leftUpperLeg, side), ll = side_index(Slot::leftLowerLeg, side),
               ft = side_index(Slot::leftFoot, side), to = side_index(Slot::leftToes, side);
  const float a = rig.sides[side].thigh * w.scale, b = rig.sides[side].shin * w.scale;
  inherit(rig, w, ul);
  place(rig, w, ul);
  const quat d_foot = quat_normalize(qmul_yaw(yaw_quat(foot.planted_yaw), conj(w.yaw)));
  vec3 knee_pole = quat_rotate(d_foot, yaw_rotate(w.yaw, vec3(side == 0 ? -0.1f : 0.1f, 0.0f, -1.0f)));
  TwoBoneResult r = solve_two_bone(w.p[ul], foot.planted, a, b, knee_pole, yaw_rotate(w.yaw, vec3(0, 0, -1)), kT.leg_soft);
  // The knee's hinge: the bend axis of the solved plane (the shin bends backward).
  const vec3 hinge0 = yaw_rotate(w.yaw, rig.sides[side].knee_hinge);
  const vec3 shin0 = yaw_rotate(w.yaw, rig.slots.bone_dir[ll]);
  w.d[ul] = align_frames(yaw_rotate(w.yaw, rig.slots.bone_dir[ul]), hinge0, (r.mid - w.p[ul]) / a, r.hinge);
  w.d[ll] = rig.sides[side].leg_planar ? turn_about_hinge(w.d[ul], shin0, (r.end - r.mid) / b, r.hinge)
                                  : align_frames(shin0, hinge0, (r.end - r.mid) / b, r.hinge);
  w.p[ll] = r.mid;
  w.p[ft] = r.end;
  w.d[ft] = d_foot;
  if (rig.slots.node[to] >= 0) {
    w.d[to] = d_foot;
    place(rig, w, to);
  }
}


// ---- the torso and the heading (solve_full's steps) ------------------------------------------

// 2a. The heading the body turns toward: the head's, biased toward the hands (reaching to one side
//     turns the body a little; a hand near the head's vertical says nothing).
float heading_target(const IkRig& rig, const TrackingFrame& tf, const vec3& head_t, float head_yaw, float s) {
  vec3 acc(0.0f);
  for (const TrackedPose* h : {&tf.left, &tf.right}) {
    if (!h->valid) continue;
    vec3 d = horizontal(h->position - head_t);
    if (glm::length(d) > 0.1f * s * rig.body.torso_length) acc += glm::normalize(d);
  }
  if (!(glm::length(acc) > 0.2f)) return head_yaw;
  float off = wrap_angle(std::atan2(-acc.x, -acc.z) - head_yaw);
  return head_yaw + std::clamp(kT.hand_yaw_bias * off, -kT.hand_yaw_bias_max, kT.hand_yaw_bias_max);
}

// 2b. The body follows its target past a dead zone (quickly) and drifts back under the head
//     inside it (slowly), never turned further than yaw_max_twist from the head.
void follow_heading(IkState& st, float target, float head_yaw, float dt) {
  if (!st.initialised) st.body_yaw = target;
  float err = wrap_angle(target - st.body_yaw);
  float excess = std::abs(err) > kT.yaw_dead_zone ? err - std::copysign(kT.yaw_dead_zone, err) : 0.0f;
  st.body_yaw += excess * std::min(1.0f, dt * kT.yaw_follow_rate) + (err - excess) * std::min(1.0f, dt * kT.yaw_recentre_rate);
  float rel = std::clamp(wrap_angle(st.body_yaw - head_yaw), -kT.yaw_max_twist, kT.yaw_max_twist);
  st.body_yaw = wrap_angle(head_yaw + rel);
}

// 2c. The chest turns toward a hand that reaches further forward than the other (a punch, a
//     one-handed reach): the shoulders take a share of the hands' forward offset. Walking, the
//     arms swing and the chest stays: the turn fades out with the body's speed.
float hand_twist(const IkRig& rig, const TrackingFrame& tf, const vec3& head_t, const quat& yaw, float s, float speed) {
  if (!tf.left.valid || !tf.right.valid) return 0.0f;
  const float still = 1.0f - smoothstep01((speed - kT.hand_twist_walk_start) / (kT.hand_twist_walk_full - kT.hand_twist_walk_start));
  if (still <= 0.0f) return 0.0f;
  const vec3 forward = yaw_rotate(yaw, vec3(0, 0, -1));
  const float ahead = glm::dot(tf.left.position - head_t, forward) - glm::dot(tf.right.position - head_t, forward);
  const float width = glm::length(rig.slots.rest_pos[index(Slot::leftUpperArm)] - rig.slots.rest_pos[index(Slot::rightUpperArm)]) * s;
  if (!(width > 1e-6f)) return 0.0f;
  return still * std::clamp(-std::atan2(kT.hand_twist_gain * ahead, width), -kT.hand_twist_max, kT.hand_twist_max);
}

// 3a. How far the top of the spine (neck base, else head) stands above the hips: a head that drops
//     is shared between a crouch (hips down) and a stoop (torso leaning forward); looking down
//     favours the stoop, and small drops (posture, soft knees) are the knees' alone.
float spine_rise(const IkRig& rig, const quat& hmd_q, const vec3& head_t, float s) {
  const size_t hips = index(Slot::hips), head = index(Slot::head);
  const int top = rig.slots.node[index(Slot::neck)] >= 0 ? static_cast<int>(index(Slot::neck)) : static_cast<int>(head);
  const float hips_stand = rig.body.hips_stand * s;
  const float head_stand = hips_stand + (rig.slots.rest_pos[head].y - rig.slots.rest_pos[hips].y) * s;
  const float top_y = head_t.y - (rig.slots.rest_pos[head].y - rig.slots.rest_pos[top].y) * s;
  const float pitch = std::asin(std::clamp(-quat_rotate(hmd_q, vec3(0, 0, -1)).y, -1.0f, 1.0f));
  const float stoop = smoothstep01((pitch - kT.stoop_pitch_start) / (kT.stoop_pitch_full - kT.stoop_pitch_start));
  const float crouch_share = kT.crouch_share_level + (kT.crouch_share_looking_down - kT.crouch_share_level) * stoop;
  const float drop = std::max(0.0f, head_stand - head_t.y);
  const float stoop_drop = (1.0f - crouch_share) * std::max(0.0f, drop - kT.stoop_min_drop * rig.body.torso_length * s);
  const float hips_y = hips_stand - (drop - stoop_drop);
  return top_y - hips_y;
}

// 3b. The forward lean that brings the spine's vertical extent down to `want`: each segment (hips,
//     spine, chest) leans by its share of it; a few Newton steps on sum(len_k cos(share_k lean)).
float spine_lean(const IkRig& rig, float s, float want) {
  const size_t segs[3] = {index(Slot::hips), index(Slot::spine), index(Slot::chest)};
  float len[3] = {0, 0, 0};
  for (int k = 0; k < 3; ++k)
    if (rig.slots.node[segs[k]] >= 0) len[k] = rig.slots.bone[segs[k]].y * s;
  float lean = 0.0f;
  float total = len[0] + len[1] + len[2];
  if (want < total) {
    lean = std::acos(std::clamp(want / std::max(total, 1e-6f), -1.0f, 1.0f));
    for (int it = 0; it < 2; ++it) {
      float f = -want, df = 0.0f;
      for (int k = 0; k < 3; ++k) {
        f += len[k] * std::cos(kT.lean_share[k] * lean);
        df -= len[k] * kT.lean_share[k] * std::sin(kT.lean_share[k] * lean);
      }
      if (std::abs(df) < 1e-6f) break;
      lean = std::clamp(lean - f / df, 0.0f, kT.lean_max);
    }
  }
  return std::min(lean, kT.lean_max);
}

// 4a. The spine chain's rotations: the head's twist (relative to the body) and the lean, each
//     bone taking its share by a normalised blend of the whole turn; a missing chest moves with
//     the spine.
void bend_spine(const IkRig& rig, WorkPose& w, float head_rel, float hand_twist, float lean) {
  const vec3 right = yaw_rotate(w.yaw, vec3(1, 0, 0));
  const quat lean_all = glm::angleAxis(-lean, right);
  const quat identity(1, 0, 0, 0);
  const size_t chain[4] = {index(Slot::hips), index(Slot::spine), index(Slot::chest), index(Slot::neck)};
  for (int k = 0; k < 4; ++k) {
    size_t sl = chain[k];
    if (rig.slots.node[sl] < 0) continue;
    const quat twist = yaw_quat(kT.twist_share[k] * head_rel + kT.hand_twist_share[k] * hand_twist);
    w.d[sl] = quat_normalize(yaw_qmul(twist, nlerp(identity, lean_all, kT.lean_share[k])));
  }
  if (rig.slots.node[index(Slot::chest)] < 0) w.d[index(Slot::chest)] = w.d[index(Slot::spine)];
}

// 4b. The head takes the headset's rotation; the neck is neutral when the eyes look a little down
//     (the normal line of sight, 10-15 degrees below the horizon) and bends by its share of the
//     head's turn away from that.
void turn_neck_and_head(const IkRig& rig, WorkPose& w, const quat& d_head) {
  const size_t chest = index(Slot::chest), spine = index(Slot::spine), neck = index(Slot::neck);
  quat d_upper = rig.slots.node[chest] >= 0 ? w.d[chest] : w.d[spine];
  if (rig.slots.node[neck] >= 0) {
    const quat pitch_up(std::cos(0.5f * kT.neutral_gaze_pitch), std::sin(0.5f * kT.neutral_gaze_pitch), 0.0f, 0.0f);
    const quat d_head_neutral = qmul(d_head, qmul_yaw(yaw_qmul(w.yaw, pitch_up), conj(w.yaw)));
    w.d[neck] = glm::normalize(nlerp(d_upper, d_head_neutral, kT.neck_share));
  }
  w.d[index(Slot::head)] = d_head;
}

// 4c. The posed spine hangs below the head: built up from the hips at the origin, then moved so
//     that the head joint lands exactly on its target.
void hang_torso_below_head(const IkRig& rig, WorkPose& w, const vec3& head_t) {
  const size_t hips = index(Slot::hips), head = index(Slot::head);
  w.p[hips] = vec3(0.0f);
  for (size_t sl : {index(Slot::spine), index(Slot::chest), index(Slot::neck), head})
    if (rig.slots.node[sl] >= 0) place(rig, w, sl);
  const vec3 shift = head_t - w.p[head];
  for (size_t sl : {hips, index(Slot::spine), index(Slot::chest), index(Slot::neck), head})
    if (rig.slots.node[sl] >= 0) w.p[sl] += shift;
  w.p[head] = head_t;
}

// 4d. Where this torso puts a shoulder joint (the upper arm's), its clavicle at rest.
vec3 shoulder_joint(const IkRig& rig, const WorkPose& w, int side) {
  const size_t sh = side_index(Slot::leftShoulder, side), ua = side_index(Slot::leftUpperArm, side);
  const bool clavicle = rig.slots.node[sh] >= 0;
  const int p = rig.slots.parent[clavicle ? sh : ua];
  if (p < 0) return w.p[ua];
  const vec3 offset = clavicle ? rest_offset(rig, w, sh) + rest_offset(rig, w, ua) : rest_offset(rig, w, ua);
  return w.p[p] + quat_rotate(w.d[p], offset);
}

// 4e. How far the tracked controllers lie beyond the fully stretched arms from where this torso
//     puts the shoulders (0: every one within reach).
float reach_deficit(const IkRig& rig, const WorkPose& w, const TrackingFrame& tf) {
  float deficit = 0.0f;
  for (int side = 0; side < 2; ++side) {
    const TrackedPose& t = side == 0 ? tf.left : tf.right;
    if (!t.valid) continue;
    const float reach = (1.0f - kT.arm_soft) * kArmStretchMax * (rig.sides[side].upper_arm + rig.sides[side].forearm) * w.scale;
    deficit += std::max(0.0f, glm::length(t.position - shoulder_joint(rig, w, side)) - reach);
  }
  return deficit;
}

// 6a. The body's travel is the head's, smoothed over a step (nodding moves the solved hips more
//     than walking does); the lightly smoothed head velocity carries sway and bob.
void track_travel(IkState& st, const vec3& head_t, float dt) {
  if (st.initialised && dt > 0.0f) {
    vec3 v = (head_t - st.last_head) / dt;
    if (!is_finite(v) || glm::length(v) > 20.0f) v = vec3(0.0f);
    st.head_velocity = glm::mix(st.head_velocity, v, filter_gain(dt, kT.sway_smoothing));
    st.body_velocity = glm::mix(st.body_velocity, v, filter_gain(dt, kT.velocity_smoothing));
  }
  st.last_head = head_t;
}

}  // namespace

void solve_full(const IkRig& rig, const TrackingFrame& tf, IkState& st, float dt, IkOutput& out) {
  WorkPose w = kFreshWorkPose;
  w.scale = st.scale;
  const float s = st.scale;
  const quat hmd_q = st.head.rotation;

  // 1. Head joint from the headset (the eyes sit at a fixed offset in the head).
  const vec3 head_t = st.head.position - quat_rotate(hmd_q, rig.body.eye_offset * s);
  const float head_yaw = view_yaw(hmd_q);

  // 2. Body heading: the head's, biased toward the hands, with a dead zone, clamped to the head.
  follow_heading(st, heading_target(rig, tf, head_t, head_yaw, s), head_yaw, dt);
  const float yaw = st.body_yaw;
  w.yaw = yaw_quat(yaw);
  const quat d_head = quat_normalize(qmul_yaw(hmd_q, conj(w.yaw)));

  // 3. Torso: the hips' height from the crouch / stoop share, the lean from the spine's geometry.
  const float lean = spine_lean(rig, s, spine_rise(rig, hmd_q, head_t, s));

  // 4. Spine chain: rotations shared along it, then the hips hung below the neck so that the
  //    head lands exactly on its target. A leaning torso lifts the shoulders toward the head: when
  //    a controller lies beyond the stretched arm's reach (an avatar with short arms reaching for
  //    the floor), straighter leans are tried and the body eases toward the one that reaches best.
  const float head_rel = wrap_angle(head_yaw - yaw);
  const float twist = hand_twist(rig, tf, head_t, w.yaw, s, glm::length(horizontal(st.body_velocity)));
  auto pose_torso = [&](float torso_lean) {
    bend_spine(rig, w, head_rel, twist, torso_lean);
    turn_neck_and_head(rig, w, d_head);
    hang_torso_below_head(rig, w, head_t);
  };
  float keep = 1.0f;
  pose_torso(lean);
  bool searched = false;
  if (float best = lean > 0.1f ? reach_deficit(rig, w, tf) : 0.0f; best > 0.0f) {
    searched = true;
    for (float k : kT.reach_lean_keep) {
      pose_torso(lean * k);
      const float d = reach_deficit(rig, w, tf);
      if (d < best - 1e-3f * s) {
        best = d;
        keep = k;
      }
    }
  }
  st.lean_keep = st.initialised ? st.lean_keep + (keep - st.lean_keep) * filter_gain(dt, kT.reach_lean_smoothing) : keep;
  if (st.lean_keep > 0.999f) st.lean_keep = 1.0f;
  if (searched || st.lean_keep < 1.0f) pose_torso(lean * st.lean_keep);

  // 5. Arms.
  const quat head_yaw_q = yaw_quat(head_yaw);
  for (int side = 0; side < 2; ++side) {
    const TrackedPose& tp = side == 0 ? tf.left : tf.right;
    HandTarget t = hand_target(rig, side, tp, head_t, head_yaw_q, w.yaw, s, dt, st.hands[side]);
    solve_arm(rig, w, side, t, st.hands[side], dt);
  }

  // 6. Legs: feet planted on the floor, stepping when the body moved or turned away from them.
  track_travel(st, head_t, dt);
  update_feet(rig, w, head_t, yaw, st, dt);
  for (int side = 0; side < 2; ++side) solve_leg(rig, w, side, st.feet[side]);

  write_output(rig, w, out);
}

}  // namespace ik

void solve(const IkRig& rig, const Calibration& calibration, const TrackingFrame& tracking, IkState& state, float dt,
           IkOutput& out) {
  ik::solve_guarded(rig, ik::solve_full, calibration, tracking, state, dt, out);
}

namespace ik {

void solve_guarded(const IkRig& rig, BodySolver body_solver, const Calibration& calibration,
                   const TrackingFrame& tracking, IkState& state, float dt, IkOutput& out) {
  if (!(dt >= 0.0f)) dt = 0.0f;
  dt = std::min(dt, 0.1f);
  if (!rig.valid()) {
    out.local_rotation.fill(quat(1, 0, 0, 0));
    out.hips_translation = vec3(0.0f);
    out.root_position = vec3(0.0f);
    out.root_rotation = quat(1, 0, 0, 0);
    out.scale = 1.0f;
    return;
  }
  // Calibration: eye height matches the user's; a new height is a recalibration (fresh state).
  float height = calibration.height;
  if (!(height > 0.3f && height < 3.5f)) height = 1.7f;
  if (state.initialised && height != state.calibrated_height) state.reset();
  if (!state.initialised) {
    state.calibrated_height = height;
    state.scale = height * kEyeHeightRatio / rig.eye_height();
  }
  // A new arm span refits the arms without a fresh state (the pose does not jump).
  if (!state.initialised || calibration.arm_span != state.calibrated_arm_span) {
    Calibration c = calibration;
    c.height = height;
    const std::array<float, 2> fit = arm_fit(rig, c, state.scale);
    state.hands[0].arm_fit = fit[0];
    state.hands[1].arm_fit = fit[1];
    state.calibrated_arm_span = calibration.arm_span;
  }
  state.time += dt;
  if (tracking.head.valid) state.head = tracking.head;
  if (!state.head.valid) {
    // Nothing to follow yet: stand at the origin. The state stays uninitialised.
    ik::write_rest(rig, state.scale, vec3(0.0f), 0.0f, out);
    return;
  }
  body_solver(rig, tracking, state, dt, out);
  state.initialised = true;
  // Last line of defence: whatever went wrong numerically, never hand out a non-finite pose.
  bool finite = is_finite(out.hips_translation) && is_finite(out.root_position) && is_finite(out.root_rotation) &&
                std::isfinite(out.scale);
  for (const quat& q : out.local_rotation) finite = finite && is_finite(q);
  if (!finite) {
    state.reset();
    ik::write_rest(rig, height * kEyeHeightRatio / rig.eye_height(), vec3(0.0f), 0.0f, out);
  }
}

}  // namespace ik

std::array<float, 2> arm_fit(const IkRig& rig, const Calibration& calibration, float scale) {
  std::array<float, 2> fit{1.0f, 1.0f};
  if (!(calibration.arm_span > 0.0f) || !rig.valid()) return fit;
  const float wrists = calibration.arm_span - 2.0f * kHandLengthRatio * calibration.height;
  const float shoulders = glm::length(rig.rest_position(Slot::leftUpperArm) - rig.rest_position(Slot::rightUpperArm)) * scale;
  const float user_arm = 0.5f * (wrists - shoulders);
  for (int side = 0; side < 2; ++side) {
    const float arm = (rig.sides[side].upper_arm + rig.sides[side].forearm) * scale;
    const float f = user_arm / arm;
    fit[side] = std::isfinite(f) ? std::clamp(f, kArmStretchMin, kArmStretchMax) : 1.0f;
  }
  return fit;
}

}  // namespace embody
