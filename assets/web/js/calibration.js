// The calibration step of entering VR: the user stands straight and holds both arms out in a T
// once; the headset's height gives the standing height and the wrists' spread the arm span, which
// the page sends as `calibrate` (protocol section 3.1) so the server fits the avatar to this user.
// Without it (skipped, or a client that never sends it) the server measures both by itself.
//
// No three.js and no DOM here: detectTPose() is pure (a node test feeds it poses) and
// CalibrationStep is a small state machine fed each XR frame's pose with a clock.

// The solver's ratios (common/ik/solver.hpp): eye height over standing height, and hand length
// (wrist to fingertip) over standing height. The controllers sit at the wrists (xr-input.js), so
// a fingertip-to-fingertip span is the wrists' spread plus two hands.
export const EYE_HEIGHT_RATIO = 0.936;
export const HAND_LENGTH_RATIO = 0.108;

// What counts as a T: the wrists at least this share of the height apart (arms down or forward
// are far narrower), level with each other, and held that steadily for that long.
export const MIN_SPREAD_SHARE = 0.65;
export const MAX_LEVEL_DIFFERENCE = 0.15;  // metres between the two wrists' heights
export const MAX_SPREAD_VARIATION = 0.03;  // metres, largest minus smallest spread over the hold
export const HOLD_SECONDS = 1;
// Without a T by then the step gives up quietly: the server measures the user itself.
export const SKIP_AFTER_SECONDS = 20;
// How long "Calibrated" stays up.
export const DONE_SHOW_SECONDS = 1.5;

// The protocol's limits for calibrate (section 3.1): outside them the server answers bad_field.
export const MIN_HEIGHT = 0.5;
export const MAX_HEIGHT = 2.5;
export const MAX_ARM_SPAN = 3;

// One frame's pose ({head, left, right} positions in the tracking space, floor at y = 0, or null
// where untracked) -> {height, spread} when it is a T, otherwise null.
export function tPoseOf(head, left, right) {
  if (!head || !left || !right) return null;
  const height = head[1] / EYE_HEIGHT_RATIO;
  if (!(height > 0)) return null;
  const spread = Math.hypot(left[0] - right[0], left[1] - right[1], left[2] - right[2]);
  if (spread < MIN_SPREAD_SHARE * height) return null;
  if (Math.abs(left[1] - right[1]) >= MAX_LEVEL_DIFFERENCE) return null;
  return { height, spread };
}

// The calibration a run of samples ({t: seconds, head, left, right}, oldest first) shows, or null:
// every sample of the last HOLD_SECONDS (back to one at least that old) a T, the spread steady
// over them. Height and arm span are the hold's means, checked against the protocol's limits.
export function detectTPose(samples) {
  if (!samples.length) return null;
  const end = samples[samples.length - 1].t;
  let n = 0, heights = 0, spreads = 0, lo = Infinity, hi = -Infinity;
  let held = false;
  for (let i = samples.length - 1; i >= 0; i--) {
    const s = samples[i];
    const t = tPoseOf(s.head, s.left, s.right);
    if (!t) return null;
    n++;
    heights += t.height;
    spreads += t.spread;
    lo = Math.min(lo, t.spread);
    hi = Math.max(hi, t.spread);
    if (end - s.t >= HOLD_SECONDS) {
      held = true;
      break;
    }
  }
  if (!held || hi - lo >= MAX_SPREAD_VARIATION) return null;
  const height = heights / n;
  const armSpan = spreads / n + 2 * HAND_LENGTH_RATIO * height;
  if (!(height >= MIN_HEIGHT && height <= MAX_HEIGHT)) return null;
  if (!(armSpan > 0 && armSpan <= MAX_ARM_SPAN)) return null;
  // Millimetres are all the solver can use (and keep the message short).
  return { height: Math.round(height * 1000) / 1000, arm_span: Math.round(armSpan * 1000) / 1000 };
}

function spreadRange(samples) {
  let lo = Infinity, hi = -Infinity;
  for (const s of samples) {
    const d = Math.hypot(s.left[0] - s.right[0], s.left[1] - s.right[1], s.left[2] - s.right[2]);
    lo = Math.min(lo, d);
    hi = Math.max(hi, d);
  }
  return hi - lo;
}

// The step itself. phase: 'off' (never started: the desktop), 'waiting' (no T yet), 'holding' (a
// T, not yet held long enough or steadily), 'done' (result sent), 'skipped' (gave up, or left VR).
// update() returns the calibration once, on the frame it is found; the caller sends it.
export class CalibrationStep {
  constructor() {
    this.phase = 'off';
    this.result = null;       // the last {height, arm_span} found
    this.startedAt = 0;
    this.doneAt = 0;
    this.samples = [];
  }

  start(now) {
    this.phase = 'waiting';
    this.startedAt = now;
    this.samples.length = 0;
  }

  // Leaving VR in the middle: nothing found, nothing sent.
  stop() {
    if (this.phase === 'waiting' || this.phase === 'holding') this.phase = 'skipped';
    this.samples.length = 0;
  }

  get active() {
    return this.phase === 'waiting' || this.phase === 'holding';
  }

  // Whether the overlay should show: while asking, and a moment after the result.
  showing(now) {
    return this.active || (this.phase === 'done' && now - this.doneAt < DONE_SHOW_SECONDS);
  }

  // Share of the hold done (0..1), for the overlay.
  progress(now) {
    if (this.phase !== 'holding' || !this.samples.length) return 0;
    return Math.min(1, (now - this.samples[0].t) / HOLD_SECONDS);
  }

  secondsLeft(now) {
    return Math.max(0, SKIP_AFTER_SECONDS - (now - this.startedAt));
  }

  // now: seconds; head/left/right: tracking-space positions (null where not tracked this frame).
  update(now, head, left, right) {
    if (!this.active) return null;
    if (now - this.startedAt >= SKIP_AFTER_SECONDS) {
      this.stop();
      return null;
    }
    if (!tPoseOf(head, left, right)) {
      this.samples.length = 0;
      this.phase = 'waiting';
      return null;
    }
    this.phase = 'holding';
    this.samples.push({ t: now, head: [...head], left: [...left], right: [...right] });
    // Keep the last HOLD_SECONDS and the one sample before them (the hold must span all of it),
    // and only the steady part: when the arms move, the hold starts again from there.
    while (this.samples.length > 2 && now - this.samples[1].t >= HOLD_SECONDS) this.samples.shift();
    while (this.samples.length > 1 && spreadRange(this.samples) >= MAX_SPREAD_VARIATION) this.samples.shift();
    const found = detectTPose(this.samples);
    if (!found) return null;  // not held long enough yet, or implausible: keep asking
    this.phase = 'done';
    this.doneAt = now;
    this.result = found;
    this.samples.length = 0;
    return found;
  }
}
