// A short buffer of snapshot entries per avatar, sampled a little in the past so that motion is
// smooth between ticks: positions are lerped, rotations slerped (nlerp on the shorter arc).
//
// Time base: the server's tick counter. Each snapshot's tick maps to local time through an offset
// (receive time minus tick time) tracked as the smallest offset seen recently, i.e. the least
// delayed arrival; the render time is now minus that offset minus a delay of a couple of ticks.

const BUFFER = 8;

export class SnapshotClock {
  constructor() {
    this.reset(72);
  }

  reset(tickRate) {
    this.tickMs = 1000 / (tickRate || 72);
    this.offset = null;
    this.lastTick = null;
    this.window = [];
  }

  // Called for each snapshot, with its tick and local receive time (performance.now()).
  observe(tick, received) {
    if (this.lastTick !== null && (tick < this.lastTick || tick - this.lastTick > 100000)) {
      this.offset = null;  // the room restarted (new server or new room): start over
      this.window = [];
    }
    this.lastTick = tick;
    const off = received - tick * this.tickMs;
    this.window.push(off);
    if (this.window.length > 120) this.window.shift();
    const best = Math.min(...this.window);
    // Move toward the best offset gently, except at the start.
    this.offset = this.offset === null ? best : this.offset + (best - this.offset) * 0.1;
  }

  // The tick (fractional) to show now.
  renderTick(now, delayTicks = 2) {
    if (this.offset === null) return null;
    return (now - this.offset) / this.tickMs - delayTicks;
  }
}

export class EntryBuffer {
  constructor() {
    this.items = [];  // {tick, entry}, oldest first
    this.out = null;
  }

  push(tick, entry) {
    const last = this.items[this.items.length - 1];
    if (last && tick <= last.tick) {
      if (tick < last.tick) this.items.length = 0;  // restarted
      else return;
    }
    this.items.push({ tick, entry });
    if (this.items.length > BUFFER) this.items.shift();
  }

  latest() {
    return this.items.length ? this.items[this.items.length - 1].entry : null;
  }

  // The entry to show at fractional tick t (null when empty). Holds the newest when t is past it
  // (no extrapolation) and the oldest when before it.
  sample(t) {
    const items = this.items;
    if (!items.length) return null;
    if (t === null || t >= items[items.length - 1].tick) return items[items.length - 1].entry;
    if (t <= items[0].tick) return items[0].entry;
    let i = items.length - 2;
    while (i > 0 && items[i].tick > t) i--;
    const a = items[i];
    const b = items[i + 1];
    const f = (t - a.tick) / (b.tick - a.tick);
    if (a.entry.bones.length !== b.entry.bones.length) return f < 0.5 ? a.entry : b.entry;
    return blend(a.entry, b.entry, f, this);
  }
}

function lerp3(a, b, f, out) {
  out[0] = a[0] + (b[0] - a[0]) * f;
  out[1] = a[1] + (b[1] - a[1]) * f;
  out[2] = a[2] + (b[2] - a[2]) * f;
  return out;
}

function nlerp(a, b, f, out) {
  const d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  const s = d < 0 ? -1 : 1;
  let n = 0;
  for (let k = 0; k < 4; k++) {
    out[k] = a[k] + (s * b[k] - a[k]) * f;
    n += out[k] * out[k];
  }
  n = 1 / Math.sqrt(n);
  for (let k = 0; k < 4; k++) out[k] *= n;
  return out;
}

function blend(a, b, f, holder) {
  let o = holder.out;
  if (!o || o.bones.length !== a.bones.length) {
    o = holder.out = {
      root_position: [0, 0, 0], root_rotation: [0, 0, 0, 1], hips_translation: [0, 0, 0], scale: 1,
      bones: a.bones.map(() => [0, 0, 0, 1]), buttons: {},
    };
  }
  o.id = b.id;
  o.ack_seq = b.ack_seq;
  o.flags = b.flags;
  lerp3(a.root_position, b.root_position, f, o.root_position);
  nlerp(a.root_rotation, b.root_rotation, f, o.root_rotation);
  o.scale = a.scale + (b.scale - a.scale) * f;
  lerp3(a.hips_translation, b.hips_translation, f, o.hips_translation);
  for (let i = 0; i < a.bones.length; i++) nlerp(a.bones[i], b.bones[i], f, o.bones[i]);
  for (const k of ['left_grip', 'left_trigger', 'right_grip', 'right_trigger'])
    o.buttons[k] = Math.round(a.buttons[k] + (b.buttons[k] - a.buttons[k]) * f);
  // The hands extension: arm stretch blends, finger curls blend per value (null on either side:
  // the newer entry's).
  const sa = a.arm_stretch ?? [1, 1], sb = b.arm_stretch ?? [1, 1];
  o.arm_stretch = [sa[0] + (sb[0] - sa[0]) * f, sa[1] + (sb[1] - sa[1]) * f];
  o.hands = a.hands && b.hands ? blendHands(a.hands, b.hands, f) : b.hands ?? null;
  return o;
}

function blendHands(a, b, f) {
  const side = (x, y) => x.map((c, i) => c.map((v, k) => Math.round(v + (y[i][k] - v) * f)));
  return { flags: b.flags, left: side(a.left, b.left), right: side(a.right, b.right) };
}
