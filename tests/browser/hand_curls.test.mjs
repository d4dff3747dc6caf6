// The hand-tracking conversion (assets/web/js/hand-curls.js) in node, on IWER's hand poses (the
// ones the browser test emulates): a pinch, a point and a relaxed hand give the curls they should,
// for either hand, and the wrist comes out in the solver's convention. The pinch's curls are the
// fixture tests/data/hand_curls_pinch.json that the C++ finger rig tests pose every avatar with
// (EMBODY_UPDATE_FIXTURES=1 rewrites it).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import { fileURLToPath } from 'node:url';
import { handCurls, wristPose, curlsFromButtons } from '../../assets/web/js/hand-curls.js';
import { pinchHandPose } from 'iwer/lib/device/configs/hand/pinch.js';
import { relaxedHandPose } from 'iwer/lib/device/configs/hand/relaxed.js';
import { pointHandPose } from 'iwer/lib/device/configs/hand/point.js';

const FIXTURE = fileURLToPath(new URL('../data/hand_curls_pinch.json', import.meta.url));

// IWER's left-hand joint matrices; the right hand as IWER mirrors it (XRHandInput.js).
const MIRROR = [1, -1, -1, 0, -1, 1, 1, 0, -1, 1, 1, 0, -1, 1, 1, 1];
function joints(pose, side = 'left') {
  const out = {};
  for (const [name, j] of Object.entries(pose.jointTransforms)) {
    out[name] = Array.from(j.offsetMatrix, (v, i) => (side === 'right' ? v * MIRROR[i] : v));
  }
  return out;
}

test('a pinch: the thumb and index curl, the ring and little stay open', () => {
  for (const side of ['left', 'right']) {
    const [thumb, index, middle, ring, little] = handCurls(joints(pinchHandPose, side));
    const relaxed = handCurls(joints(relaxedHandPose, side));
    assert.ok(index[0] > 150, `${side} index knuckle ${index}`);
    assert.ok(thumb[0] > relaxed[0][0] + 80, `${side} thumb base ${thumb} vs relaxed ${relaxed[0]}`);
    assert.ok(ring[0] < 60 && little[0] < 60, `${side} ${ring} ${little}`);
    assert.ok(middle[0] < index[0], `${side} the middle follows less than the index`);
  }
});

test('a point: the index straight, the other fingers curled', () => {
  for (const side of ['left', 'right']) {
    const [, index, middle, ring, little] = handCurls(joints(pointHandPose, side));
    assert.ok(index[0] < 60 && index[1] < 30, `${side} index ${index}`);
    for (const f of [middle, ring, little]) assert.ok(f[0] > 150 && f[1] > 150, `${side} ${f}`);
  }
});

test('a relaxed hand: nothing curled far', () => {
  for (const f of handCurls(joints(relaxedHandPose))) assert.ok(f[0] < 60 && f[1] < 60, `${f}`);
});

test('the two hands mirror each other', () => {
  for (const pose of [pinchHandPose, pointHandPose, relaxedHandPose]) {
    const l = handCurls(joints(pose, 'left')), r = handCurls(joints(pose, 'right'));
    l.forEach((f, i) => f.forEach((v, k) => assert.ok(Math.abs(v - r[i][k]) <= 1, `finger ${i}: ${f} vs ${r[i]}`)));
  }
});

test('the wrist in the solver convention: -Z to the middle knuckle, +Y toward the thumb', () => {
  for (const side of ['left', 'right']) {
    const j = joints(relaxedHandPose, side);
    const { position, rotation: [x, y, z, w] } = wristPose(j);
    // The rotation's Z and Y columns.
    const zc = [2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)];
    const yc = [2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)];
    const to = (name) => j[name].slice(12, 15).map((v, i) => v - position[i]);
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const mid = to('middle-finger-phalanx-proximal');
    assert.ok(-dot(zc, mid) / Math.hypot(...mid) > 0.99, `${side} -Z along the fingers`);
    const thumb = to('thumb-tip');
    assert.ok(dot(yc, thumb) > 0.02, `${side} +Y toward the thumb: ${dot(yc, thumb)}`);
  }
});

test('buttons: index = trigger, the others = grip, thumb half the larger', () => {
  assert.deepEqual(curlsFromButtons(200, 51), [[100, 100, 0], [51, 51, 0], [200, 200, 0], [200, 200, 0], [200, 200, 0]]);
});

test('the pinch fixture the C++ tests read matches', () => {
  const want = {
    source: 'IWER pinchHandPose, pointHandPose and relaxedHandPose (left hand) through assets/web/js/hand-curls.js',
    fingers: ['thumb', 'index', 'middle', 'ring', 'little'],
    pinch: handCurls(joints(pinchHandPose)),
    point: handCurls(joints(pointHandPose)),
    relaxed: handCurls(joints(relaxedHandPose)),
  };
  if (process.env.EMBODY_UPDATE_FIXTURES === '1') fs.writeFileSync(FIXTURE, `${JSON.stringify(want, null, 1)}\n`);
  assert.deepEqual(JSON.parse(fs.readFileSync(FIXTURE, 'utf8')), want);
});
