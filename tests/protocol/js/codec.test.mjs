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
    'client_messages', 'server_messages', 'errors']) {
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

test('encodePose writes the golden bytes and decodePose reads the golden values', () => {
  for (const v of vectors.poses) {
    assert.equal(hex(codec.encodePose(v.pose)), v.hex, v.name);
    assert.deepEqual(codec.decodePose(unhex(v.hex)), v.decoded, v.name);
    // ArrayBuffer input (a WebSocket with binaryType 'arraybuffer') decodes the same.
    assert.deepEqual(codec.decodePose(unhex(v.hex).buffer), v.decoded, v.name);
  }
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
    assert.deepEqual(codec.decodeSnapshot(unhex(v.hex)), v.decoded, v.name);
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
    assert.deepEqual(m, JSON.parse(v.text), v.name);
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
