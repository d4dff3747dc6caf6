// Embody wire protocol v1: the browser (and node) twin of the C++ library embody_protocol.
// Same byte layouts, same quaternion packing bit for bit, same error codes and decoder messages;
// both are checked against protocol/golden/vectors.json. The spec is protocol/PROTOCOL.md.
//
// Conventions: vectors are [x, y, z], quaternions [x, y, z, w] (glTF order); field names are the
// wire's snake_case; frames are Uint8Array (an ArrayBuffer or DataView is accepted as input).
// Decoders throw ProtocolError (with .code, the wire error code) on a bad frame or message.

export const PROTOCOL_VERSION = 1;
export const FRAME_KIND = Object.freeze({ POSE: 1, SNAPSHOT: 2, VOICE: 3 });

export const POSE_FRAME_SIZE = 96;
export const POSE_FRAME_WITH_HANDS_SIZE = 128;  // 96 + the hands block (flag bit 3)
// KNOWN: the flag bits a v1 frame may set (bits 4-7 are reserved). `hands` is the "hands"
// extension's bit (PROTOCOL.md 4.4), also spelled HANDS like the others.
export const POSE_FLAGS = Object.freeze({ HEAD: 1, LEFT: 2, RIGHT: 4, HANDS: 8, hands: 8, KNOWN: 15 });
export const DEFAULT_POSE_LIMITS = Object.freeze({ max_radius: 50, quat_norm_tolerance: 0.01 });

export const SNAPSHOT_HEADER_SIZE = 8;
export const SNAPSHOT_ENTRY_FIXED_SIZE = 44;
export const MAX_SNAPSHOT_BONES = 21;
// EXTENDED / extended: the entry carries the "hands" extension (arm stretch and hands block).
export const ENTRY_FLAGS = Object.freeze({ HEAD_TRACKED: 1, LEFT_TRACKED: 2, RIGHT_TRACKED: 4, EXTENDED: 8, extended: 8 });
export const SNAPSHOT_EXTENSION_SIZE = 36;  // u16 arm_stretch x 2, then the hands block

// The "hands" extension (PROTOCOL.md 4.4): hello.features / welcome.features name it; its block
// is 32 bytes: hand_flags, version, then per hand (left, right) five fingers in this order, each
// [curl_base 0..255, curl_tip 0..255, spread -127..127].
export const FEATURES = Object.freeze({ HANDS: 'hands', VOICE: 'voice' });
export const FINGERS = Object.freeze(['thumb', 'index', 'middle', 'ring', 'little']);
export const HANDS_BLOCK_SIZE = 32;
export const HANDS_VERSION = 1;
export const HAND_FLAGS = Object.freeze({ LEFT_TRACKED: 1, RIGHT_TRACKED: 2, KNOWN: 3 });
const ARM_STRETCH_UNIT = 32768;

// The "voice" extension (PROTOCOL.md 4.5): a voice frame (kind 3) is an 8-byte header and one
// Opus packet, 9..512 bytes in all; a snapshot whose header byte 1 has SNAPSHOT_VOICE_FLAG carries
// voice records (speaker, seq, length, capture_ms, the packet) after its last entry.
export const VOICE_HEADER_SIZE = 8;
export const MAX_VOICE_FRAME_SIZE = 512;
export const MAX_VOICE_PAYLOAD = MAX_VOICE_FRAME_SIZE - VOICE_HEADER_SIZE;  // 504
export const VOICE_RECORD_HEADER_SIZE = 12;
export const SNAPSHOT_VOICE_FLAG = 0x80;
// What the reference client encodes (and the limits the reference server applies).
export const VOICE_CODEC = Object.freeze({
  codec: 'opus', sampleRate: 48000, numberOfChannels: 1, frameMs: 20, bitrate: 24000, maxFramesPerSecond: 60,
});

// The 21 body slots in canonical wire order (common/avatar/humanoid.hpp). A snapshot entry carries the
// rotations of the slots its avatar has (the catalog's `bones`), in this order.
export const BODY_SLOTS = Object.freeze([
  'hips', 'spine', 'chest', 'neck', 'head',
  'leftShoulder', 'leftUpperArm', 'leftLowerArm', 'leftHand',
  'rightShoulder', 'rightUpperArm', 'rightLowerArm', 'rightHand',
  'leftUpperLeg', 'leftLowerLeg', 'leftFoot', 'leftToes',
  'rightUpperLeg', 'rightLowerLeg', 'rightFoot', 'rightToes',
]);

// Error codes: fatal ones are followed by a close with close_code (protocol_error.cpp).
export const ERRORS = Object.freeze({
  bad_json: { fatal: false, close_code: 0 },
  json_too_deep: { fatal: false, close_code: 0 },
  json_too_large: { fatal: true, close_code: 1009 },
  not_an_object: { fatal: false, close_code: 0 },
  unknown_type: { fatal: false, close_code: 0 },
  missing_field: { fatal: false, close_code: 0 },
  bad_field: { fatal: false, close_code: 0 },
  protocol_version: { fatal: true, close_code: 4426 },
  hello_required: { fatal: true, close_code: 1002 },
  hello_timeout: { fatal: true, close_code: 4408 },
  already_joined: { fatal: false, close_code: 0 },
  name_too_long: { fatal: false, close_code: 0 },
  bad_room_name: { fatal: false, close_code: 0 },
  unknown_room: { fatal: false, close_code: 0 },
  unknown_avatar: { fatal: false, close_code: 0 },
  room_full: { fatal: false, close_code: 0 },
  too_many_rooms: { fatal: false, close_code: 0 },
  too_many_connections: { fatal: true, close_code: 1013 },
  rate_limited: { fatal: false, close_code: 0 },
  room_creation_rate: { fatal: false, close_code: 0 },
  frame_too_large: { fatal: true, close_code: 1009 },
  bad_frame_kind: { fatal: true, close_code: 1003 },
  bad_frame_size: { fatal: true, close_code: 1002 },
  pose_invalid: { fatal: false, close_code: 0 },
  pose_rate: { fatal: false, close_code: 0 },
  voice_invalid: { fatal: false, close_code: 0 },
  voice_rate: { fatal: false, close_code: 0 },
  voice_forbidden: { fatal: false, close_code: 0 },
  token_missing: { fatal: true, close_code: 4401 },
  token_malformed: { fatal: true, close_code: 4401 },
  token_bad_signature: { fatal: true, close_code: 4401 },
  token_alg_none: { fatal: true, close_code: 4401 },
  token_expired: { fatal: true, close_code: 4401 },
  room_forbidden: { fatal: false, close_code: 0 },
  origin_forbidden: { fatal: true, close_code: 4403 },
  stalled: { fatal: true, close_code: 4408 },
  server_shutdown: { fatal: true, close_code: 1001 },
  server_busy: { fatal: true, close_code: 1013 },
  internal: { fatal: true, close_code: 1011 },
});

export class ProtocolError extends Error {
  constructor(code, message) {
    super(message);
    this.name = 'ProtocolError';
    this.code = code;
  }
}

function fail(code, message) {
  throw new ProtocolError(code, message);
}

function bytesOf(input) {
  if (input instanceof Uint8Array) return input;
  if (input instanceof ArrayBuffer) return new Uint8Array(input);
  if (ArrayBuffer.isView(input)) return new Uint8Array(input.buffer, input.byteOffset, input.byteLength);
  throw new TypeError('expected a Uint8Array, ArrayBuffer or DataView');
}

function viewOf(bytes) {
  return new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
}

// The first byte of a binary frame (0 for an empty one): FRAME_KIND.POSE or FRAME_KIND.SNAPSHOT.
export function frameKind(input) {
  const b = bytesOf(input);
  return b.length ? b[0] : 0;
}

// ---- smallest-three quaternion packing (DESIGN.md "Wire protocol v1") ----

// The same doubles the C++ codec uses; the arithmetic below follows quat_pack.cpp step by step so
// that both produce the same 32-bit word for the same float32 input.
const INV_SQRT2 = 0.7071067811865476;
const SQRT2 = 1.4142135623730951;
const STEPS = 1023;
const TO_STEPS = STEPS / SQRT2;
const FROM_STEPS = SQRT2 / STEPS;

// [x, y, z, w] -> u32. Normalises first; a zero or non-finite quaternion packs as identity.
export function packQuat(q) {
  const c = [Math.fround(q[0]), Math.fround(q[1]), Math.fround(q[2]), Math.fround(q[3])];
  const n = Math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
  if (!Number.isFinite(n) || n === 0) {
    c[0] = c[1] = c[2] = 0;
    c[3] = 1;
  } else {
    const inv = 1 / n;
    for (let i = 0; i < 4; i++) c[i] *= inv;
  }
  let largest = 0;
  for (let i = 1; i < 4; i++) if (Math.abs(c[i]) > Math.abs(c[largest])) largest = i;
  const sign = c[largest] < 0 ? -1 : 1;
  let word = largest * 0x40000000;  // bits 31-30; arithmetic keeps the value unsigned
  let shift = 20;
  for (let i = 0; i < 4; i++) {
    if (i === largest) continue;
    // Ties round up, as in quat_pack.cpp; clamping after rounding gives the same word as before.
    const s = Math.min(STEPS, Math.max(0, Math.round((sign * c[i] + INV_SQRT2) * TO_STEPS)));
    word += s * 2 ** shift;
    shift -= 10;
  }
  return word;
}

// u32 -> [x, y, z, w], a unit quaternion of float32 values.
export function unpackQuat(word) {
  word >>>= 0;
  const largest = word >>> 30;
  const c = [0, 0, 0, 0];
  let sum = 0;
  let shift = 20;
  for (let i = 0; i < 4; i++) {
    if (i === largest) continue;
    c[i] = ((word >>> shift) & 0x3ff) * FROM_STEPS - INV_SQRT2;
    sum += c[i] * c[i];
    shift -= 10;
  }
  c[largest] = Math.sqrt(Math.max(0, 1 - sum));
  const inv = 1 / Math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2] + c[3] * c[3]);
  return c.map((v) => Math.fround(v * inv));
}

// ---- the hands block (32 bytes, in pose frames and extended snapshot entries) ----

// hands = {flags, left: [[curl_base, curl_tip, spread] x 5], right: [...]}, thumb..little.
// Values are written as given (version 1); a missing finger or hand is written as zeros.
function putHands(v, at, hands) {
  v.setUint8(at, hands.flags ?? 0);
  v.setUint8(at + 1, hands.version ?? HANDS_VERSION);  // version: only for tests of bad blocks
  ['left', 'right'].forEach((side, h) => {
    const fingers = hands[side] ?? [];
    for (let i = 0; i < FINGERS.length; i++) {
      const [base, tip, spread] = fingers[i] ?? [0, 0, 0];
      const b = at + 2 + 15 * h + 3 * i;
      v.setUint8(b, base);
      v.setUint8(b + 1, tip);
      v.setInt8(b + 2, spread);
    }
  });
}

// The block as it is: {flags, left, right} (no checks; a spread of -128 reads as -127). The
// version byte is returned separately for the pose decoder's check.
function getHands(v, at) {
  const hand = (h) => FINGERS.map((_, i) => {
    const b = at + 2 + 15 * h + 3 * i;
    return [v.getUint8(b), v.getUint8(b + 1), Math.max(-127, v.getInt8(b + 2))];
  });
  return { flags: v.getUint8(at), left: hand(0), right: hand(1) };
}

// The curls of a hand without hand tracking, from its controller (as the server derives them):
// index = trigger, middle/ring/little = grip, thumb = floor(max(grip, trigger) / 2), spread 0.
export function curlsFromButtons(grip, trigger) {
  const thumb = Math.max(grip, trigger) >> 1;
  return [[thumb, thumb, 0], [trigger, trigger, 0], [grip, grip, 0], [grip, grip, 0], [grip, grip, 0]];
}

// ---- pose frame, client to server (96 bytes; 128 with a hands block) ----

const POSE_NAMES = ['head', 'left', 'right'];
const POSE_BITS = [POSE_FLAGS.HEAD, POSE_FLAGS.LEFT, POSE_FLAGS.RIGHT];

function neutralPose() {
  return { position: [0, 0, 0], rotation: [0, 0, 0, 1] };
}

// pose = {flags?, seq, client_time_ms, head, left, right, buttons, hands?}; head/left/right are
// {position, rotation} or null (absent: its flag is cleared). flags, when given, is written as is
// (tests use that to send reserved bits), except that bit 3 is set when `hands` is present: then
// the hands block follows and the frame is 128 bytes. Returns `out` (a fresh Uint8Array of the
// frame's size by default).
export function encodePose(pose, out) {
  const size = pose.hands ? POSE_FRAME_WITH_HANDS_SIZE : POSE_FRAME_SIZE;
  out ??= new Uint8Array(size);
  if (out.length < size) throw new RangeError(`encodePose: output shorter than ${size} bytes`);
  const v = viewOf(out);
  let flags = 0;
  POSE_NAMES.forEach((name, i) => { if (pose[name]) flags |= POSE_BITS[i]; });
  if (pose.flags !== undefined) flags = pose.flags;
  if (pose.hands) {
    flags |= POSE_FLAGS.HANDS;
    putHands(v, POSE_FRAME_SIZE, pose.hands);
  }
  v.setUint8(0, FRAME_KIND.POSE);
  v.setUint8(1, flags);
  v.setUint16(2, pose.seq ?? 0, true);
  v.setUint32(4, pose.client_time_ms ?? 0, true);
  POSE_NAMES.forEach((name, i) => {
    const t = pose[name] ?? neutralPose();
    const at = 8 + 28 * i;
    for (let k = 0; k < 3; k++) v.setFloat32(at + 4 * k, t.position[k], true);
    for (let k = 0; k < 4; k++) v.setFloat32(at + 12 + 4 * k, t.rotation[k], true);
  });
  const b = pose.buttons ?? {};
  v.setUint8(92, b.left_grip ?? 0);
  v.setUint8(93, b.left_trigger ?? 0);
  v.setUint8(94, b.right_grip ?? 0);
  v.setUint8(95, b.right_trigger ?? 0);
  return out;
}

// Validates like the server does (decode_pose in pose_frame.cpp) and returns
// {flags, seq, client_time_ms, head, left, right, buttons, hands}. Rotations of valid poses come
// back normalised; poses whose flag is clear come back as origin + identity; hands is null
// without a hands block.
export function decodePose(input, limits = DEFAULT_POSE_LIMITS) {
  const bytes = bytesOf(input);
  // Kind before length, as pose_frame.cpp: a frame of another kind is reported as that.
  if (bytes.length && bytes[0] !== FRAME_KIND.POSE) fail('bad_frame_kind', `pose.kind: ${bytes[0]}, expected 1`);
  // The length follows from flag bit 3; a frame too short to have flags is measured against 96.
  const withHands = bytes.length > 1 && (bytes[1] & POSE_FLAGS.HANDS) !== 0;
  if (withHands && bytes.length !== POSE_FRAME_WITH_HANDS_SIZE)
    fail('bad_frame_size', `pose: ${bytes.length} bytes, expected 128 (hands block flagged)`);
  if (!withHands && bytes.length !== POSE_FRAME_SIZE) fail('bad_frame_size', `pose: ${bytes.length} bytes, expected 96`);
  const v = viewOf(bytes);
  const flags = bytes[1];
  if (flags & ~POSE_FLAGS.KNOWN) fail('pose_invalid', 'pose.flags: reserved bits set');
  // Missing limits take the defaults; the C++ limits are float32: compare against the same values.
  const l = { ...DEFAULT_POSE_LIMITS, ...limits };
  const radius = Math.fround(l.max_radius);
  const tolerance = Math.fround(l.quat_norm_tolerance);
  const out = { flags, seq: v.getUint16(2, true), client_time_ms: v.getUint32(4, true) };
  POSE_NAMES.forEach((name, i) => {
    if (!(flags & POSE_BITS[i])) {
      out[name] = neutralPose();
      return;
    }
    const at = 8 + 28 * i;
    const p = [0, 1, 2].map((k) => v.getFloat32(at + 4 * k, true));
    const q = [0, 1, 2, 3].map((k) => v.getFloat32(at + 12 + 4 * k, true));
    const where = `pose.${name}.`;
    if (!p.every(Number.isFinite)) fail('pose_invalid', where + 'position: not finite');
    if (!q.every(Number.isFinite)) fail('pose_invalid', where + 'rotation: not finite');
    if (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] > radius * radius)
      fail('pose_invalid', where + 'position: farther from the room origin than the limit');
    const n = Math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (Math.abs(n - 1) > tolerance) fail('pose_invalid', where + 'rotation: not a unit quaternion');
    out[name] = { position: p, rotation: q.map((c) => Math.fround(c / n)) };
  });
  out.buttons = { left_grip: bytes[92], left_trigger: bytes[93], right_grip: bytes[94], right_trigger: bytes[95] };
  out.hands = null;
  if (withHands) {
    const version = bytes[POSE_FRAME_SIZE + 1];
    if (version !== HANDS_VERSION) fail('pose_invalid', `pose.hands.version: ${version}, expected 1`);
    out.hands = getHands(v, POSE_FRAME_SIZE);
    if (out.hands.flags & ~HAND_FLAGS.KNOWN) fail('pose_invalid', 'pose.hands.flags: reserved bits set');
  }
  return out;
}

// Serial-number order of the wrapping u16 seq: true when a is newer than b.
export function seqNewer(a, b) {
  return a !== b && ((a - b) & 0xffff) < 0x8000;
}

// ---- snapshot frame, server to client ----

export function snapshotEntrySize(boneCount, extended = false) {
  return SNAPSHOT_ENTRY_FIXED_SIZE + 4 * boneCount + (extended ? SNAPSHOT_EXTENSION_SIZE : 0);
}

// A factor on the wire (encode_arm_stretch in snapshot_frame.cpp): round(f x 32768) clamped to
// 0..65535, a non-finite f as 1.
function armStretchWord(f) {
  const x = Number.isFinite(f) ? Math.fround(f) : 1;
  return Math.min(65535, Math.max(0, Math.round(x * ARM_STRETCH_UNIT)));
}

// snapshot = {tick, entries: [{id, ack_seq, flags, root_position, root_rotation, scale,
// hips_translation, bones: [[x,y,z,w], ...], buttons, arm_stretch?, hands?}]}. An entry with
// `hands` is written extended (flag bit 3 set, arm_stretch default [1, 1]). The server's encoder
// is the C++ one; this one serves tests and tools.
export function encodeSnapshot(snapshot) {
  const entries = snapshot.entries ?? [];
  const voice = snapshot.voice ?? null;  // [{speaker, seq, capture_ms, data}]: sets the voice flag
  if (entries.length > 65535) throw new RangeError('encodeSnapshot: more than 65535 avatars');
  let size = SNAPSHOT_HEADER_SIZE;
  for (const e of entries) {
    if (e.bones.length > MAX_SNAPSHOT_BONES) throw new RangeError('encodeSnapshot: bone_count over 21');
    size += snapshotEntrySize(e.bones.length, !!e.hands);
  }
  for (const r of voice ?? []) size += VOICE_RECORD_HEADER_SIZE + r.data.length;
  const out = new Uint8Array(size);
  const v = viewOf(out);
  v.setUint8(0, FRAME_KIND.SNAPSHOT);
  v.setUint8(1, voice ? SNAPSHOT_VOICE_FLAG : 0);
  v.setUint16(2, entries.length, true);
  v.setUint32(4, snapshot.tick >>> 0, true);
  let at = SNAPSHOT_HEADER_SIZE;
  for (const e of entries) {
    v.setUint32(at, e.id >>> 0, true);
    v.setUint16(at + 4, e.ack_seq ?? 0, true);
    v.setUint8(at + 6, e.bones.length);
    v.setUint8(at + 7, (e.flags ?? 0) | (e.hands ? ENTRY_FLAGS.EXTENDED : 0));
    for (let k = 0; k < 3; k++) v.setFloat32(at + 8 + 4 * k, e.root_position[k], true);
    v.setUint32(at + 20, packQuat(e.root_rotation), true);
    v.setFloat32(at + 24, e.scale ?? 1, true);
    for (let k = 0; k < 3; k++) v.setFloat32(at + 28 + 4 * k, e.hips_translation[k], true);
    let b = at + 40;
    for (const q of e.bones) {
      v.setUint32(b, packQuat(q), true);
      b += 4;
    }
    const btn = e.buttons ?? {};
    out[b] = btn.left_grip ?? 0;
    out[b + 1] = btn.left_trigger ?? 0;
    out[b + 2] = btn.right_grip ?? 0;
    out[b + 3] = btn.right_trigger ?? 0;
    if (e.hands) {
      const [l, r] = e.arm_stretch ?? [1, 1];
      v.setUint16(b + 4, armStretchWord(l), true);
      v.setUint16(b + 6, armStretchWord(r), true);
      putHands(v, b + 8, { ...e.hands, version: HANDS_VERSION });
    }
    at += snapshotEntrySize(e.bones.length, !!e.hands);
  }
  for (const r of voice ?? []) {
    putVoiceRecord(v, out, at, r);
    at += VOICE_RECORD_HEADER_SIZE + r.data.length;
  }
  return out;
}

function putVoiceRecord(v, out, at, r) {
  v.setUint32(at, r.speaker >>> 0, true);
  v.setUint16(at + 4, r.seq & 0xffff, true);
  v.setUint16(at + 6, r.data.length, true);
  v.setUint32(at + 8, r.capture_ms >>> 0, true);
  out.set(bytesOf(r.data), at + VOICE_RECORD_HEADER_SIZE);
}

// Validates and decodes a snapshot (decode_snapshot in snapshot_frame.cpp, same errors). Every
// entry has arm_stretch [l, r] ([1, 1] when not extended) and hands (null when not extended).
export function decodeSnapshot(input) {
  const bytes = bytesOf(input);
  if (bytes.length && bytes[0] !== FRAME_KIND.SNAPSHOT) fail('bad_frame_kind', `snapshot.kind: ${bytes[0]}, expected 2`);
  if (bytes.length < SNAPSHOT_HEADER_SIZE)
    fail('bad_frame_size', `snapshot: ${bytes.length} bytes, shorter than the header`);
  if (bytes[1] & ~SNAPSHOT_VOICE_FLAG) fail('bad_field', 'snapshot.reserved: not zero');
  const hasVoice = (bytes[1] & SNAPSHOT_VOICE_FLAG) !== 0;
  const v = viewOf(bytes);
  const count = v.getUint16(2, true);
  const tick = v.getUint32(4, true);
  const entries = new Array(count);
  let at = SNAPSHOT_HEADER_SIZE;
  for (let i = 0; i < count; i++) {
    const place = `snapshot.entries[${i}]`;
    if (bytes.length - at < SNAPSHOT_ENTRY_FIXED_SIZE) fail('bad_frame_size', `${place}: truncated`);
    const boneCount = bytes[at + 6];
    if (boneCount > MAX_SNAPSHOT_BONES) fail('bad_field', `${place}.bone_count: ${boneCount}, at most 21`);
    const extended = (bytes[at + 7] & ENTRY_FLAGS.EXTENDED) !== 0;
    const size = snapshotEntrySize(boneCount, extended);
    if (bytes.length - at < size) fail('bad_frame_size', `${place}: truncated`);
    const bones = new Array(boneCount);
    for (let k = 0; k < boneCount; k++) bones[k] = unpackQuat(v.getUint32(at + 40 + 4 * k, true));
    const b = at + 40 + 4 * boneCount;
    entries[i] = {
      id: v.getUint32(at, true),
      ack_seq: v.getUint16(at + 4, true),
      flags: bytes[at + 7],
      root_position: [0, 1, 2].map((k) => v.getFloat32(at + 8 + 4 * k, true)),
      root_rotation: unpackQuat(v.getUint32(at + 20, true)),
      scale: v.getFloat32(at + 24, true),
      hips_translation: [0, 1, 2].map((k) => v.getFloat32(at + 28 + 4 * k, true)),
      bones,
      buttons: { left_grip: bytes[b], left_trigger: bytes[b + 1], right_grip: bytes[b + 2], right_trigger: bytes[b + 3] },
      arm_stretch: extended
        ? [v.getUint16(b + 4, true) / ARM_STRETCH_UNIT, v.getUint16(b + 6, true) / ARM_STRETCH_UNIT]
        : [1, 1],
      hands: extended ? getHands(v, b + 8) : null,
    };
    at += size;
  }
  const voice = [];
  if (!hasVoice) {
    if (at !== bytes.length) fail('bad_frame_size', `snapshot: ${bytes.length - at} bytes after the last entry`);
    return { tick, entries, voice };
  }
  for (let i = 0; at !== bytes.length; i++) {
    if (bytes.length - at < VOICE_RECORD_HEADER_SIZE) fail('bad_frame_size', `snapshot.voice[${i}]: truncated`);
    const length = v.getUint16(at + 6, true);
    if (length === 0 || length > MAX_VOICE_PAYLOAD)
      fail('bad_field', `snapshot.voice[${i}].length: ${length}, expected 1..${MAX_VOICE_PAYLOAD}`);
    if (bytes.length - at < VOICE_RECORD_HEADER_SIZE + length) fail('bad_frame_size', `snapshot.voice[${i}]: truncated`);
    voice.push({
      speaker: v.getUint32(at, true),
      seq: v.getUint16(at + 4, true),
      capture_ms: v.getUint32(at + 8, true),
      data: bytes.slice(at + VOICE_RECORD_HEADER_SIZE, at + VOICE_RECORD_HEADER_SIZE + length),
    });
    at += VOICE_RECORD_HEADER_SIZE + length;
  }
  return { tick, entries, voice };
}

// ---- voice frame, client to server (kind 3) ----

// frame = {seq, capture_ms, data: Uint8Array (the Opus packet), flags?}. Written as given (a test
// may send a bad frame on purpose); the reference server takes 1..504 bytes of data.
export function encodeVoice(frame) {
  const data = bytesOf(frame.data);
  const out = new Uint8Array(VOICE_HEADER_SIZE + data.length);
  const v = viewOf(out);
  v.setUint8(0, FRAME_KIND.VOICE);
  v.setUint8(1, frame.flags ?? 0);
  v.setUint16(2, frame.seq & 0xffff, true);
  v.setUint32(4, frame.capture_ms >>> 0, true);
  out.set(data, VOICE_HEADER_SIZE);
  return out;
}

// Validates and decodes a voice frame (decode_voice in voice_frame.cpp, same errors).
export function decodeVoice(input) {
  const bytes = bytesOf(input);
  if (bytes.length && bytes[0] !== FRAME_KIND.VOICE) fail('bad_frame_kind', `voice.kind: ${bytes[0]}, expected 3`);
  if (bytes.length > MAX_VOICE_FRAME_SIZE)
    fail('voice_invalid', `voice: ${bytes.length} bytes, the limit is ${MAX_VOICE_FRAME_SIZE}`);
  if (bytes.length <= VOICE_HEADER_SIZE)
    fail('voice_invalid', `voice: ${bytes.length} bytes, expected ${VOICE_HEADER_SIZE + 1}..${MAX_VOICE_FRAME_SIZE}`);
  if (bytes[1] !== 0) fail('voice_invalid', 'voice.flags: reserved bits set');
  const v = viewOf(bytes);
  return {
    flags: bytes[1],
    seq: v.getUint16(2, true),
    capture_ms: v.getUint32(4, true),
    data: bytes.slice(VOICE_HEADER_SIZE),
  };
}

// ---- control messages (JSON text frames) ----

// Field order per type, as the C++ encoder writes them (type first): with it, both sides produce
// the same text for the same message.
const FIELDS = Object.freeze({
  hello: ['protocol', 'name', 'room', 'avatar', 'token', 'height', 'features'],
  join: ['room'],
  set_avatar: ['avatar'],
  calibrate: ['height', 'arm_span'],
  ping: ['t'],
  bye: [],
  welcome: ['protocol', 'id', 'room', 'tick_rate', 'peers', 'features'],
  peer_joined: ['peer'],
  peer_left: ['id'],
  peer_avatar: ['id', 'avatar'],
  error: ['code', 'message', 'fatal'],
  pong: ['t', 'server_time'],
  redirect: ['url'],
});
const PEER_FIELDS = ['id', 'name', 'avatar'];
const CLIENT_TYPES = new Set(['hello', 'join', 'set_avatar', 'calibrate', 'ping', 'bye']);

// An empty `features` is left out, as the C++ encoder does (the field is optional).
function ordered(obj, fields) {
  const out = {};
  for (const f of fields) {
    if (obj[f] === undefined || obj[f] === null) continue;
    if (f === 'features' && obj[f].length === 0) continue;
    out[f] = obj[f];
  }
  return out;
}

function encodeMessage(msg) {
  const fields = FIELDS[msg.type];
  if (!fields) throw new TypeError(`unknown message type ${msg.type}`);
  const body = { type: msg.type, ...ordered(msg, fields) };
  if (body.peers) body.peers = body.peers.map((p) => ordered(p, PEER_FIELDS));
  if (body.peer) body.peer = ordered(body.peer, PEER_FIELDS);
  return JSON.stringify(body);
}

// Any client message object ({type: 'hello', ...}) -> its JSON text.
export function encodeClientMessage(msg) {
  if (!CLIENT_TYPES.has(msg.type)) throw new TypeError(`not a client message: ${msg.type}`);
  return encodeMessage(msg);
}

// Any server message object -> its JSON text (for tests and mock servers).
export function encodeServerMessage(msg) {
  if (CLIENT_TYPES.has(msg.type) || !FIELDS[msg.type]) throw new TypeError(`not a server message: ${msg.type}`);
  return encodeMessage(msg);
}

// features: e.g. ['hands'] (FEATURES.HANDS); the server's welcome.features says which it took.
export const hello = ({ name, room, avatar, token, height, features }) =>
  encodeClientMessage({ type: 'hello', protocol: PROTOCOL_VERSION, name, room, avatar, token, height, features });
export const join = (room) => encodeClientMessage({ type: 'join', room });
export const setAvatar = (avatar) => encodeClientMessage({ type: 'set_avatar', avatar });
export const calibrate = (height, arm_span) => encodeClientMessage({ type: 'calibrate', height, arm_span });
export const ping = (t) => encodeClientMessage({ type: 'ping', t });
export const bye = () => encodeClientMessage({ type: 'bye' });

function fieldChecker(type, obj) {
  const need = (key, ok, what) => {
    if (!(key in obj)) fail('missing_field', `${type}.${key}: missing`);
    if (!ok(obj[key])) fail('bad_field', `${type}.${key}: ${what}`);
    return obj[key];
  };
  return {
    string: (key) => need(key, (v) => typeof v === 'string', 'expected a string'),
    number: (key) => need(key, (v) => typeof v === 'number', 'expected a number'),
    u32: (key) => need(key, (v) => Number.isInteger(v) && v >= 0 && v <= 0xffffffff, 'expected an integer 0..4294967295'),
    boolean: (key) => need(key, (v) => typeof v === 'boolean', 'expected true or false'),
    integer: (key) => need(key, Number.isInteger, 'expected an integer'),
    array: (key) => need(key, Array.isArray, 'expected an array'),
    object: (key) => need(key, (v) => v !== null && typeof v === 'object' && !Array.isArray(v), 'expected an object'),
  };
}

function parsePeer(place, p) {
  if (p === null || typeof p !== 'object' || Array.isArray(p)) fail('bad_field', `${place}: expected an object`);
  const f = fieldChecker(place, p);
  return { id: f.u32('id'), name: f.string('name'), avatar: f.string('avatar') };
}

// A server text frame -> a message object with exactly the fields of PROTOCOL.md (unknown extra
// fields dropped). Throws ProtocolError (bad_json, not_an_object, missing_field, bad_field,
// unknown_type) naming the field, as parse_server_message does.
export function parseServerMessage(text) {
  let obj;
  try {
    obj = JSON.parse(text);
  } catch (e) {
    fail('bad_json', `message: ${e.message}`);
  }
  if (obj === null || typeof obj !== 'object' || Array.isArray(obj)) fail('not_an_object', 'message: not a JSON object');
  if (!('type' in obj)) fail('missing_field', 'message.type: missing');
  if (typeof obj.type !== 'string') fail('bad_field', 'message.type: expected a string');
  const t = obj.type;
  const f = fieldChecker(t, obj);
  switch (t) {
    case 'welcome': {
      const m = { type: t, protocol: f.integer('protocol'), id: f.u32('id'), room: f.string('room'), tick_rate: f.u32('tick_rate') };
      m.peers = f.array('peers').map((p, i) => parsePeer(`welcome.peers[${i}]`, p));
      m.features = 'features' in obj ? f.array('features') : [];
      m.features.forEach((s, i) => {
        if (typeof s !== 'string') fail('bad_field', `welcome.features[${i}]: expected a string`);
      });
      m.features = [...m.features];
      return m;
    }
    case 'peer_joined':
      if (!('peer' in obj)) fail('missing_field', 'peer_joined.peer: missing');
      return { type: t, peer: parsePeer('peer_joined.peer', obj.peer) };
    case 'peer_left':
      return { type: t, id: f.u32('id') };
    case 'peer_avatar':
      return { type: t, id: f.u32('id'), avatar: f.string('avatar') };
    case 'error':
      return { type: t, code: f.string('code'), message: f.string('message'), fatal: f.boolean('fatal') };
    case 'pong':
      return { type: t, t: f.number('t'), server_time: f.number('server_time') };
    case 'redirect':
      return { type: t, url: f.string('url') };
    default:
      fail('unknown_type', 'message.type: not a server message of protocol 1');
  }
}
