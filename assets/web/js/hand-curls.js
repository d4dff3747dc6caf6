// WebXR hand tracking (25 joints per hand) -> the wire's per-finger curls, and the wrist as the
// solver's controller pose. Pure functions on joint matrices (XRJointPose.transform.matrix, 16
// numbers column-major, all in one space), so node tests feed them IWER's hand poses directly.
//
// Per finger, thumb..little: curl_base = the knuckle's bend (the thumb: its base, the metacarpal
// joint), curl_tip = the two outer joints' bends averaged, both over CURL_RANGE (a right angle; the
// thumb's base over THUMB_BASE_RANGE), 0..255; spread = the knuckle's sideways angle over its
// range, -127..127, + away from the middle finger (the middle finger: + toward the thumb). The C++
// finger rig (common/ik/finger_rig.cpp) poses an avatar's joints over the same ranges.

export const XR_FINGERS = ['thumb', 'index-finger', 'middle-finger', 'ring-finger', 'pinky-finger'];
export const CURL_RANGE = Math.PI / 2;
export const THUMB_BASE_RANGE = Math.PI / 4;
export const SPREAD_RANGE = 0.35;        // 20 degrees
export const THUMB_SPREAD_RANGE = 0.44;  // 25 degrees

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const norm = (a) => {
  const l = Math.hypot(a[0], a[1], a[2]);
  return l > 1e-9 ? scale(a, 1 / l) : [0, 0, 0];
};
const across = (v, unit) => sub(v, scale(unit, dot(v, unit)));
const position = (m) => [m[12], m[13], m[14]];

// The joints of one finger, wrist first, as positions.
function chain(joints, finger) {
  const names = finger === 'thumb'
    ? ['wrist', 'thumb-metacarpal', 'thumb-phalanx-proximal', 'thumb-phalanx-distal', 'thumb-tip']
    : ['wrist', `${finger}-metacarpal`, `${finger}-phalanx-proximal`, `${finger}-phalanx-intermediate`,
       `${finger}-phalanx-distal`, `${finger}-tip`];
  return names.map((n) => position(joints[n]));
}

// The bend from segment u to v: signed about `axis` when one is given (a bend toward the palm is
// positive), else the plain angle between them.
function bend(u, v, axis) {
  if (!axis) return Math.acos(Math.max(-1, Math.min(1, dot(norm(u), norm(v)))));
  return Math.atan2(dot(cross(u, v), axis), dot(u, v));
}

const toByte = (v) => Math.max(0, Math.min(255, Math.round(v * 255)));
const toSigned = (v) => Math.max(-127, Math.min(127, Math.round(v * 127)));

// The hand's frame from the joints: the palm faces the wrist joint's -Y (WebXR: -Y out of the
// palm), the thumb's side is from the little finger's knuckle to the index's.
function handFrame(joints) {
  const w = joints.wrist;
  const palm = norm([-w[4], -w[5], -w[6]]);
  const thumbSide = norm(sub(position(joints['index-finger-phalanx-proximal']), position(joints['pinky-finger-phalanx-proximal'])));
  return { palm, thumbSide };
}

// [curl_base, curl_tip, spread] of one finger.
function fingerCurl(joints, finger, frame) {
  const p = chain(joints, finger);
  const segs = [];
  for (let i = 1; i < p.length; i++) segs.push(sub(p[i], p[i - 1]));
  const thumb = finger === 'thumb';
  // The knuckle: the thumb's base joint (between its first two segments), else the finger's
  // second joint (the metacarpal is still in the palm).
  const k = thumb ? 0 : 1;
  const ref = norm(segs[k]);
  const palmward = norm(across(frame.palm, ref));
  const curlAxis = thumb ? null : norm(cross(ref, palmward));
  const base = bend(segs[k], segs[k + 1], curlAxis);
  const tip = (bend(segs[k + 1], segs[k + 2], curlAxis) + bend(segs[k + 2], segs[k + 3], curlAxis)) / 2;
  const side = norm(across(across(frame.thumbSide, ref), palmward));
  const away = finger === 'ring-finger' || finger === 'pinky-finger' ? -1 : 1;
  const sideways = Math.asin(Math.max(-1, Math.min(1, dot(norm(segs[k + 1]), side)))) * away;
  return [
    toByte(base / (thumb ? THUMB_BASE_RANGE : CURL_RANGE)),
    toByte(tip / CURL_RANGE),
    toSigned(sideways / (thumb ? THUMB_SPREAD_RANGE : SPREAD_RANGE)),
  ];
}

// joints: {jointName: matrix} for all 25 joints -> [[curl_base, curl_tip, spread] x 5].
export function handCurls(joints) {
  const frame = handFrame(joints);
  return XR_FINGERS.map((f) => fingerCurl(joints, f, frame));
}

// The wrist joint in the solver's controller convention: -Z along the fingers (toward the middle
// finger's knuckle), +Y toward the thumb. -> {position: [x, y, z], rotation: [x, y, z, w]}.
export function wristPose(joints) {
  const w = position(joints.wrist);
  const z = norm(sub(w, position(joints['middle-finger-phalanx-proximal'])));
  const y = norm(across(handFrame(joints).thumbSide, z));
  const x = cross(y, z);
  return { position: w, rotation: quatFromBasis(x, y, z) };
}

// The rotation whose columns are x, y, z (orthonormal, right-handed), as [x, y, z, w].
function quatFromBasis(x, y, z) {
  const [m00, m10, m20] = x, [m01, m11, m21] = y, [m02, m12, m22] = z;
  const t = m00 + m11 + m22;
  let q;
  if (t > 0) {
    const s = 0.5 / Math.sqrt(t + 1);
    q = [(m21 - m12) * s, (m02 - m20) * s, (m10 - m01) * s, 0.25 / s];
  } else if (m00 > m11 && m00 > m22) {
    const s = 2 * Math.sqrt(1 + m00 - m11 - m22);
    q = [0.25 * s, (m01 + m10) / s, (m02 + m20) / s, (m21 - m12) / s];
  } else if (m11 > m22) {
    const s = 2 * Math.sqrt(1 + m11 - m00 - m22);
    q = [(m01 + m10) / s, 0.25 * s, (m12 + m21) / s, (m02 - m20) / s];
  } else {
    const s = 2 * Math.sqrt(1 + m22 - m00 - m11);
    q = [(m02 + m20) / s, (m12 + m21) / s, 0.25 * s, (m10 - m01) / s];
  }
  const l = Math.hypot(...q);
  return q.map((v) => v / l);
}

// The curls a hand without hand tracking gets from its buttons (as the server derives them):
// index = trigger; middle, ring, little = grip; thumb = max(grip, trigger) / 2; no spread.
export function curlsFromButtons(grip, trigger) {
  const thumb = Math.floor(Math.max(grip, trigger) / 2);
  return [[thumb, thumb, 0], [trigger, trigger, 0], [grip, grip, 0], [grip, grip, 0], [grip, grip, 0]];
}
