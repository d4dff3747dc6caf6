// The VR calibration step's detection (assets/web/js/calibration.js) under node alone: a T held
// steadily for a second gives height = headset height / 0.936 and arm span = wrist spread plus two
// hands (2 * 0.108 * height); arms down, uneven arms, a moving spread, a hold too short and
// heights or spans outside the protocol's limits give nothing. Then the step's state machine on a
// clock: waiting -> holding -> done once, the hold restarting after a wobble, the skip after 20 s.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  detectTPose, tPoseOf, CalibrationStep, SKIP_AFTER_SECONDS,
} from '../../assets/web/js/calibration.js';

const HZ = 72;

// A T in the tracking space: the headset at `eye` metres, the wrists `spread` apart at `y`
// (right higher by `tilt`), a little in front of the headset.
function tee({ eye = 1.685, spread = 1.56, y = 1.45, tilt = 0 } = {}) {
  return { head: [0, eye, 0], left: [-spread / 2, y, -0.05], right: [spread / 2, y + tilt, -0.05] };
}

// `seconds` of frames at 72 Hz from t0; pose(t) gives each frame's pose.
function frames(seconds, pose, t0 = 0) {
  const out = [];
  for (let i = 0; i <= Math.round(seconds * HZ); i++) {
    const t = t0 + i / HZ;
    out.push({ t, ...pose(t) });
  }
  return out;
}

const near = (a, b, tol, what) => assert.ok(Math.abs(a - b) <= tol, `${what}: ${a} vs ${b}`);

test('a T held steadily for a second gives the height and the arm span', () => {
  const r = detectTPose(frames(1.05, () => tee()));
  assert.ok(r, 'detected');
  near(r.height, 1.685 / 0.936, 0.001, 'height');
  near(r.arm_span, 1.56 + 2 * 0.108 * (1.685 / 0.936), 0.001, 'arm span');
  // A smaller user: the same formulas.
  const s = detectTPose(frames(1.2, () => tee({ eye: 1.4, spread: 1.2, y: 1.2 })));
  near(s.height, 1.4 / 0.936, 0.001, 'small height');
  near(s.arm_span, 1.2 + 2 * 0.108 * (1.4 / 0.936), 0.001, 'small arm span');
});

test('a T held for less than a second is not yet a calibration', () => {
  assert.equal(detectTPose(frames(0.9, () => tee())), null);
  assert.equal(detectTPose([]), null);
  // A second of T after arms down counts; arms down within the last second does not.
  const down = frames(0.5, () => tee({ spread: 0.4, y: 0.85 }));
  assert.ok(detectTPose([...down, ...frames(1.05, () => tee(), 0.51)]));
  assert.equal(detectTPose([...frames(0.6, () => tee()), ...frames(0.5, () => tee({ spread: 0.4, y: 0.85 }), 0.61)]), null);
});

test('arms down or forward are no T', () => {
  assert.equal(detectTPose(frames(1.1, () => tee({ spread: 0.4, y: 0.85 }))), null);
  assert.equal(detectTPose(frames(1.1, () => tee({ spread: 0.5, y: 1.4 }))), null);
  // Just under and just over 0.65 of the height.
  const h = 1.685 / 0.936;
  assert.equal(tPoseOf(...Object.values(tee({ spread: 0.64 * h })) ), null);
  assert.ok(tPoseOf(...Object.values(tee({ spread: 0.66 * h }))));
  // Untracked controllers or headset.
  assert.equal(tPoseOf(null, [0, 1.4, 0], [1.5, 1.4, 0]), null);
  assert.equal(tPoseOf([0, 1.6, 0], null, [1.5, 1.4, 0]), null);
});

test('uneven arms are no T', () => {
  assert.equal(detectTPose(frames(1.1, () => tee({ tilt: 0.17 }))), null);
  assert.equal(detectTPose(frames(1.1, () => tee({ tilt: -0.16 }))), null);
  assert.ok(detectTPose(frames(1.1, () => tee({ tilt: 0.1 }))), 'a 10 cm difference is level enough');
});

test('a spread that moves is no steady T', () => {
  // +-2 cm at 2 Hz: 4 cm from narrowest to widest.
  const wobble = (a) => (t) => tee({ spread: 1.56 + a * Math.sin(2 * Math.PI * 2 * t) });
  assert.equal(detectTPose(frames(1.1, wobble(0.02))), null);
  assert.ok(detectTPose(frames(1.1, wobble(0.01))), '+-1 cm is steady enough');
  // Arms still opening: 5 cm over the second.
  assert.equal(detectTPose(frames(1.1, (t) => tee({ spread: 1.5 + 0.05 * t }))), null);
});

test('implausible heights and spans give nothing', () => {
  assert.equal(detectTPose(frames(1.1, () => tee({ eye: 2.5, spread: 2.0, y: 2.1 }))), null, 'taller than 2.5 m');
  assert.equal(detectTPose(frames(1.1, () => tee({ eye: 0.4, spread: 0.4, y: 0.3 }))), null, 'shorter than 0.5 m');
  assert.equal(detectTPose(frames(1.1, () => tee({ eye: 1.8, spread: 2.8 }))), null, 'arm span over 3 m');
  assert.equal(detectTPose(frames(1.1, () => tee({ eye: -1 }))), null, 'headset under the floor');
  assert.ok(detectTPose(frames(1.1, () => tee({ eye: 2.3, spread: 1.8, y: 1.9 }))), '2.46 m is allowed');
});

// Runs the step over frames; returns what update() gave and the phases seen.
function run(step, fs) {
  const found = [];
  const phases = [];
  for (const f of fs) {
    const r = step.update(f.t, f.head, f.left, f.right);
    if (r) found.push({ t: f.t, ...r });
    if (phases[phases.length - 1] !== step.phase) phases.push(step.phase);
  }
  return { found, phases };
}

test('the step: waiting, holding, done once; a wobble restarts the hold', () => {
  const step = new CalibrationStep();
  assert.equal(step.phase, 'off');
  assert.equal(step.update(0, ...Object.values(tee())), null, 'not started: nothing');
  step.start(0);
  const fs = [
    ...frames(2, () => tee({ spread: 0.4, y: 0.85 })),
    ...frames(0.5, () => tee(), 2.01),
    ...frames(0.2, () => tee({ spread: 1.62 }), 2.52),  // the arms move 6 cm
    ...frames(2, () => tee(), 2.73),
  ];
  const { found, phases } = run(step, fs);
  assert.deepEqual(phases, ['waiting', 'holding', 'done']);
  assert.equal(found.length, 1, 'one calibration');
  // The steady second after the wobble, not before it.
  assert.ok(found[0].t >= 2.73 + 1 && found[0].t < 2.73 + 1.1, `found at ${found[0].t}`);
  near(found[0].arm_span, 1.56 + 2 * 0.108 * (1.685 / 0.936), 0.001, 'arm span');
  assert.ok(step.showing(found[0].t + 1) && !step.showing(found[0].t + 2), '"Calibrated" shows for a moment');
  // Started again (Recalibrate): a new T, a new result.
  step.start(10);
  const again = run(step, frames(1.1, () => tee({ spread: 1.4 }), 10));
  assert.equal(again.found.length, 1);
  near(again.found[0].arm_span, 1.4 + 2 * 0.108 * (1.685 / 0.936), 0.001, 'second arm span');
});

test('the step gives up after 20 s without a T, and when stopped', () => {
  const step = new CalibrationStep();
  step.start(5);
  const { found, phases } = run(step, frames(SKIP_AFTER_SECONDS + 0.5, () => tee({ spread: 0.4, y: 0.85 }), 5));
  assert.deepEqual(phases, ['waiting', 'skipped']);
  assert.equal(found.length, 0);
  assert.equal(step.update(30, ...Object.values(tee())), null, 'skipped: a late T is ignored');
  assert.equal(step.showing(30), false);
  step.start(40);
  run(step, frames(0.5, () => tee(), 40));
  assert.equal(step.phase, 'holding');
  step.stop();
  assert.equal(step.phase, 'skipped');
  assert.equal(run(step, frames(1.5, () => tee(), 41)).found.length, 0);
});
