// The browser codec (protocol/js/embody-protocol.js) against the golden vectors the C++ codec
// generated (protocol/golden/vectors.json). Run: node --test tests/protocol/js/codec.test.mjs
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';

import * as codec from '../../../protocol/js/embody-protocol.js';

const vectors = JSON.parse(
  readFileSync(new URL('../../../protocol/golden/vectors.json', import.meta.url), 'utf8'));

const hex = (bytes) => Buffer.from(bytes).toString('hex');
const unhex = (s) => new Uint8Array(Buffer.from(s, 'hex'));

test('golden file is protocol 1 and has every section', () => {
  assert.equal(vectors.protocol, codec.PROTOCOL_VERSION);
  for (const key of ['quats', 'poses', 'bad_poses', 'snapshots', 'bad_snapshots',
    'voice_frames', 'bad_voice_frames', 'voice_snapshots', 'client_messages', 'server_messages', 'errors']) {
    assert.ok(vectors[key].length > 0, key);
  }
});

test('packQuat and unpackQuat match the C++ words and values bit for bit', () => {
  for (const v of vectors.quats) {
    const word = codec.packQuat(v.quat);
    assert.equal(word, v.packed, v.name);
    const le = new Uint8Array(4);
    new DataView(le.buffer).setUint32(0, word, true);
    assert.equal(hex(le), v.hex, v.name);
    assert.deepEqual(codec.unpackQuat(v.packed), v.unpacked, v.name);
  }
});

// The vectors leave out what a frame does not carry: decodePose gives hands null then, and
// decodeSnapshot gives a plain entry arm_stretch [1, 1] and hands null.
const decodedPose = (v) => ({ hands: null, ...v.decoded });
const decodedSnapshot = (v) => ({
  ...v.decoded, entries: v.decoded.entries.map((e) => ({ arm_stretch: [1, 1], hands: null, ...e })), voice: [],
});

test('encodeVoice writes the golden bytes and decodeVoice reads them back', () => {
  for (const v of vectors.voice_frames) {
    assert.equal(hex(codec.encodeVoice({ seq: v.seq, capture_ms: v.capture_ms, data: unhex(v.data) })), v.hex, v.name);
    const d = codec.decodeVoice(unhex(v.hex));
    assert.deepEqual({ ...d, data: hex(d.data) }, { flags: 0, seq: v.seq, capture_ms: v.capture_ms, data: v.data }, v.name);
    assert.equal(codec.frameKind(unhex(v.hex)), codec.FRAME_KIND.VOICE);
  }
});

test('decodeVoice refuses the golden bad frames with the C++ code and message', () => {
  for (const v of vectors.bad_voice_frames) {
    assert.throws(() => codec.decodeVoice(unhex(v.hex)),
      (e) => e instanceof codec.ProtocolError && e.code === v.code && e.message === v.message,
      v.name);
  }
});

test('snapshots with voice records: encoded and decoded as the C++ codec does', () => {
  for (const v of vectors.voice_snapshots) {
    const voice = v.voice.map((r) => ({ ...r, data: unhex(r.data) }));
    assert.equal(hex(codec.encodeSnapshot({ ...v.snapshot, voice })), v.hex, v.name);
    const d = codec.decodeSnapshot(unhex(v.hex));
    assert.equal(d.entries.length, v.snapshot.entries.length, v.name);
    assert.deepEqual(d.voice.map((r) => ({ ...r, data: hex(r.data) })), v.voice, v.name);
  }
  assert.equal(codec.MAX_VOICE_PAYLOAD, 504);
  assert.equal(codec.FEATURES.VOICE, 'voice');
});

test('encodePose writes the golden bytes and decodePose reads the golden values', () => {
  let withHands = 0;
  for (const v of vectors.poses) {
    if (v.pose.hands) withHands++;
    assert.equal(hex(codec.encodePose(v.pose)), v.hex, v.name);
    assert.deepEqual(codec.decodePose(unhex(v.hex)), decodedPose(v), v.name);
    // ArrayBuffer input (a WebSocket with binaryType 'arraybuffer') decodes the same.
    assert.deepEqual(codec.decodePose(unhex(v.hex).buffer), decodedPose(v), v.name);
  }
  assert.ok(withHands >= 1);
});

test('decodePose refuses the golden bad frames with the C++ code and message', () => {
  for (const v of vectors.bad_poses) {
    assert.throws(() => codec.decodePose(unhex(v.hex)),
      (e) => e instanceof codec.ProtocolError && e.code === v.code && e.message === v.message,
      v.name);
  }
});

test('encodeSnapshot writes the golden bytes and decodeSnapshot reads the golden values', () => {
  for (const v of vectors.snapshots) {
    assert.equal(hex(codec.encodeSnapshot(v.snapshot)), v.hex, v.name);
    assert.deepEqual(codec.decodeSnapshot(unhex(v.hex)), decodedSnapshot(v), v.name);
  }
});

test('decodeSnapshot refuses the golden bad frames with the C++ code and message', () => {
  for (const v of vectors.bad_snapshots) {
    assert.throws(() => codec.decodeSnapshot(unhex(v.hex)),
      (e) => e instanceof codec.ProtocolError && e.code === v.code && e.message === v.message,
      v.name);
  }
});

test('client messages encode to the C++ text', () => {
  for (const v of vectors.client_messages) {
    const msg = JSON.parse(v.text);
    assert.equal(msg.type, v.type);
    assert.equal(codec.encodeClientMessage(msg), v.text, v.name);
  }
  const h = vectors.client_messages.find((v) => v.name === 'hello, every field');
  const { name, room, avatar, token, height } = JSON.parse(h.text);
  assert.equal(codec.hello({ name, room, avatar, token, height }), h.text);
  const c = vectors.client_messages.find((v) => v.name === 'calibrate with arm span');
  const cm = JSON.parse(c.text);
  assert.equal(codec.calibrate(cm.height, cm.arm_span), c.text);
  assert.equal(codec.bye(), '{"type":"bye"}');
  assert.equal(codec.ping(1000), '{"type":"ping","t":1000}');
  assert.equal(codec.join('studio'), '{"type":"join","room":"studio"}');
  assert.equal(codec.setAvatar('m'), '{"type":"set_avatar","avatar":"m"}');
});

test('server messages parse and re-encode to the C++ text', () => {
  for (const v of vectors.server_messages) {
    const m = codec.parseServerMessage(v.text);
    assert.equal(m.type, v.type, v.name);
    const want = JSON.parse(v.text);
    if (want.type === 'welcome') want.features ??= [];  // absent reads as none
    assert.deepEqual(m, want, v.name);
    assert.equal(codec.encodeServerMessage(m), v.text, v.name);
  }
});

test('parseServerMessage names the bad field', () => {
  const cases = [
    ['[1]', 'not_an_object', 'message: not a JSON object'],
    ['{"id":1}', 'missing_field', 'message.type: missing'],
    ['{"type":"hello"}', 'unknown_type', 'message.type: not a server message of protocol 1'],
    ['{"type":"peer_left","id":-1}', 'bad_field', 'peer_left.id: expected an integer 0..4294967295'],
    ['{"type":"error","code":"room_full","message":"m","fatal":"no"}', 'bad_field', 'error.fatal: expected true or false'],
    ['{"type":"welcome","protocol":1,"id":1,"room":"a","tick_rate":72,"peers":[{"id":3,"avatar":"y"}]}',
      'missing_field', 'welcome.peers[0].name: missing'],
    ['{"type":"pong","t":1}', 'missing_field', 'pong.server_time: missing'],
  ];
  for (const [text, code, message] of cases) {
    assert.throws(() => codec.parseServerMessage(text),
      (e) => e.code === code && e.message === message, text);
  }
  assert.throws(() => codec.parseServerMessage('{'), (e) => e.code === 'bad_json');
});

test('the error table is the C++ one', () => {
  assert.deepEqual(Object.keys(codec.ERRORS), vectors.errors.map((e) => e.code));
  for (const e of vectors.errors) {
    assert.deepEqual(codec.ERRORS[e.code], { fatal: e.fatal, close_code: e.close_code }, e.code);
  }
});

test('a pose with absent hands round-trips with their flags clear', () => {
  const frame = codec.encodePose({
    seq: 9, client_time_ms: 1000,
    head: { position: [0, 1.5, 0], rotation: [0, 0, 0, 1] }, left: null, right: null,
    buttons: { left_grip: 255 },
  });
  assert.equal(frame.length, codec.POSE_FRAME_SIZE);
  const p = codec.decodePose(frame);
  assert.equal(p.flags, codec.POSE_FLAGS.HEAD);
  assert.deepEqual(p.head, { position: [0, 1.5, 0], rotation: [0, 0, 0, 1] });
  assert.deepEqual(p.left, { position: [0, 0, 0], rotation: [0, 0, 0, 1] });
  assert.equal(p.buttons.left_grip, 255);
  assert.equal(codec.frameKind(frame), codec.FRAME_KIND.POSE);
});

test('packing error over random rotations stays under 0.005 rad', () => {
  let seed = 7;
  const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648) * 2 - 1;
  let worst = 0;
  for (let i = 0; i < 20000; i++) {
    let q = [rand(), rand(), rand(), rand()];
    const n = Math.hypot(...q);
    q = q.map((c) => c / n);
    const r = codec.unpackQuat(codec.packQuat(q));
    const dot = Math.abs(q[0] * r[0] + q[1] * r[1] + q[2] * r[2] + q[3] * r[3]);
    worst = Math.max(worst, 2 * Math.acos(Math.min(1, dot)));
  }
  assert.ok(worst < 0.005 && worst > 0.0005, `worst ${worst}`);
});

test('decodePose limits are configurable and partial limits keep the other defaults', () => {
  const frame = codec.encodePose({ head: { position: [3, 4, 0], rotation: [0, 0, 0.6 * 1.02, 0.8 * 1.02] } });
  assert.throws(() => codec.decodePose(frame, { max_radius: 4.99 }),
    (e) => e.code === 'pose_invalid' && e.message === 'pose.head.position: farther from the room origin than the limit');
  assert.throws(() => codec.decodePose(frame, { max_radius: 5 }),
    (e) => e.message === 'pose.head.rotation: not a unit quaternion');
  assert.equal(codec.decodePose(frame, { max_radius: 5, quat_norm_tolerance: 0.05 }).flags, 1);
});

test('seqNewer wraps like seq_newer', () => {
  assert.equal(codec.seqNewer(0, 65535), true);
  assert.equal(codec.seqNewer(65530, 10), false);
  assert.equal(codec.seqNewer(5, 5), false);
});

// ---- the "hands" extension (PROTOCOL.md 4.4) ----

const pinch = {
  flags: codec.HAND_FLAGS.LEFT_TRACKED,
  left: [[150, 90, 40], [170, 120, -12], [30, 20, 0], [25, 15, -20], [20, 10, -35]],
  right: [[0, 0, 0], [1, 2, 3], [4, 5, 6], [7, 8, 9], [255, 255, 127]],
};

test('the hands tables', () => {
  assert.equal(codec.POSE_FLAGS.hands, 8);
  assert.equal(codec.ENTRY_FLAGS.extended, 8);
  assert.deepEqual(codec.FINGERS, ['thumb', 'index', 'middle', 'ring', 'little']);
  assert.equal(codec.POSE_FRAME_WITH_HANDS_SIZE, 128);
});

test('encodePose with hands writes 128 bytes, sets flag bit 3, and decodes back', () => {
  const pose = { seq: 3, head: { position: [0, 1.6, 0], rotation: [0, 0, 0, 1] }, hands: pinch };
  const frame = codec.encodePose(pose);
  assert.equal(frame.length, 128);
  assert.equal(frame[1], codec.POSE_FLAGS.HEAD | codec.POSE_FLAGS.hands);
  assert.equal(frame[96], 1);   // hand_flags
  assert.equal(frame[97], 1);   // version
  assert.deepEqual([...frame.subarray(98, 101)], [150, 90, 40]);  // left thumb
  assert.equal(frame[103], 256 - 12);  // left index spread, signed
  assert.deepEqual([...frame.subarray(113, 116)], [0, 0, 0]);     // right thumb at offset 17
  assert.deepEqual(codec.decodePose(frame).hands, pinch);
  // A given flags value keeps its bits and gains bit 3.
  assert.equal(codec.encodePose({ ...pose, flags: 1 })[1], 9);
  // Without hands: 96 bytes and hands null.
  assert.equal(codec.decodePose(codec.encodePose({ seq: 1 })).hands, null);
  // Into a caller's buffer.
  const out = new Uint8Array(128);
  assert.equal(codec.encodePose(pose, out), out);
  assert.throws(() => codec.encodePose(pose, new Uint8Array(96)), RangeError);
});

test('decodePose refuses bad hands blocks like the C++ decoder', () => {
  const good = codec.encodePose({ seq: 1, hands: pinch });
  const cases = [
    [good.subarray(0, 127), 'bad_frame_size', 'pose: 127 bytes, expected 128 (hands block flagged)'],
    [Uint8Array.from([...good, 0]), 'bad_frame_size', 'pose: 129 bytes, expected 128 (hands block flagged)'],
    [codec.encodePose({ seq: 1, flags: 8 }), 'bad_frame_size', 'pose: 96 bytes, expected 128 (hands block flagged)'],
    [codec.encodePose({ seq: 1, hands: { ...pinch, version: 2 } }), 'pose_invalid', 'pose.hands.version: 2, expected 1'],
    [codec.encodePose({ seq: 1, hands: { ...pinch, flags: 4 } }), 'pose_invalid', 'pose.hands.flags: reserved bits set'],
    [codec.encodePose({ seq: 1, flags: 16 }), 'pose_invalid', 'pose.flags: reserved bits set'],
  ];
  for (const [frame, code, message] of cases) {
    assert.throws(() => codec.decodePose(frame), (e) => e.code === code && e.message === message, message);
  }
  // A spread of -128 reads as -127.
  const b = Uint8Array.from(good);
  b[100] = 0x80;
  assert.equal(codec.decodePose(b).hands.left[0][2], -127);
});

const entry = (id, extra) => ({
  id, ack_seq: 5, flags: 7, root_position: [0, 0, 0], root_rotation: [0, 0, 0, 1], scale: 1,
  hips_translation: [0, 1, 0], bones: [[0, 0, 0, 1], [0, 0, 0, 1]],
  buttons: { left_grip: 200, left_trigger: 30, right_grip: 0, right_trigger: 255 }, ...extra,
});

test('encodeSnapshot writes the extension for entries with hands, decodeSnapshot reads it', () => {
  const frame = codec.encodeSnapshot({
    tick: 1, entries: [entry(1, { hands: pinch, arm_stretch: [1.125, 0.9] }), entry(2, { hands: pinch }), entry(3)],
  });
  const plain = codec.snapshotEntrySize(2);
  assert.equal(plain, 52);
  assert.equal(codec.snapshotEntrySize(2, true), 88);
  assert.equal(frame.length, 8 + 88 + 88 + 52);
  const s = codec.decodeSnapshot(frame);
  assert.equal(s.entries[0].flags, 15);
  assert.deepEqual(s.entries[0].arm_stretch, [1.125, Math.round(0.9 * 32768) / 32768]);
  assert.deepEqual(s.entries[0].hands, pinch);
  assert.deepEqual(s.entries[1].arm_stretch, [1, 1]);
  assert.equal(s.entries[2].flags, 7);
  assert.deepEqual(s.entries[2].arm_stretch, [1, 1]);
  assert.equal(s.entries[2].hands, null);
  // The factor is clamped to the u16: 2.5 is 65535 / 32768, a negative one 0.
  const far = codec.decodeSnapshot(codec.encodeSnapshot({ tick: 1, entries: [entry(1, { hands: pinch, arm_stretch: [2.5, -1] })] }));
  assert.deepEqual(far.entries[0].arm_stretch, [65535 / 32768, 0]);
  // An extended entry cut short is bad_frame_size.
  assert.throws(() => codec.decodeSnapshot(frame.subarray(0, 8 + 87)),
    (e) => e.code === 'bad_frame_size' && e.message === 'snapshot.entries[0]: truncated');
});

test('curlsFromButtons follows the server rule', () => {
  assert.deepEqual(codec.curlsFromButtons(200, 31), [[100, 100, 0], [31, 31, 0], [200, 200, 0], [200, 200, 0], [200, 200, 0]]);
  assert.deepEqual(codec.curlsFromButtons(0, 255), [[127, 127, 0], [255, 255, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]);
});

test('hello features and welcome features', () => {
  assert.equal(codec.hello({ name: 'a', room: 'b', avatar: '', features: ['hands'] }),
    '{"type":"hello","protocol":1,"name":"a","room":"b","avatar":"","features":["hands"]}');
  assert.equal(codec.hello({ name: 'a', room: 'b', avatar: '', features: [] }),
    '{"type":"hello","protocol":1,"name":"a","room":"b","avatar":""}');
  const h = vectors.client_messages.find((v) => v.name === 'hello with features');
  const { name, room, avatar, features } = JSON.parse(h.text);
  assert.equal(codec.hello({ name, room, avatar, features }), h.text);
  const w = codec.parseServerMessage('{"type":"welcome","protocol":1,"id":1,"room":"a","tick_rate":72,"peers":[]}');
  assert.deepEqual(w.features, []);
  assert.deepEqual(codec.parseServerMessage(vectors.server_messages.find((v) => v.name === 'welcome with features').text).features, ['hands']);
  assert.deepEqual(codec.parseServerMessage(vectors.server_messages.find((v) => v.name === 'welcome with voice').text).features, ['hands', 'voice']);
  assert.throws(() => codec.parseServerMessage('{"type":"welcome","protocol":1,"id":1,"room":"a","tick_rate":72,"peers":[],"features":"hands"}'),
    (e) => e.code === 'bad_field' && e.message === 'welcome.features: expected an array');
  assert.throws(() => codec.parseServerMessage('{"type":"welcome","protocol":1,"id":1,"room":"a","tick_rate":72,"peers":[],"features":[1]}'),
    (e) => e.code === 'bad_field' && e.message === 'welcome.features[0]: expected a string');
});
