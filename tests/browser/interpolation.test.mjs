// The client's snapshot interpolation (assets/web/js/interpolation.js) in node: no browser needed.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { SnapshotClock, EntryBuffer } from '../../assets/web/js/interpolation.js';

function entry(x, angle, grip = 0) {
  const h = angle / 2;
  return {
    id: 1, ack_seq: 0, flags: 7, root_position: [x, 0, 0], root_rotation: [0, Math.sin(h), 0, Math.cos(h)], scale: 1,
    hips_translation: [0, 1, 0], bones: [[0, 0, 0, 1], [Math.sin(h), 0, 0, Math.cos(h)]],
    buttons: { left_grip: grip, left_trigger: 0, right_grip: 0, right_trigger: 0 },
  };
}

test('halfway between two ticks: positions lerp, rotations turn half way, buttons blend', () => {
  const b = new EntryBuffer();
  b.push(10, entry(0, 0, 0));
  b.push(11, entry(1, Math.PI / 2, 200));
  const e = b.sample(10.5);
  assert.ok(Math.abs(e.root_position[0] - 0.5) < 1e-9);
  const half = Math.sin(Math.PI / 8);
  assert.ok(Math.abs(e.root_rotation[1] - half) < 1e-6, `${e.root_rotation}`);
  assert.ok(Math.abs(e.bones[1][0] - half) < 1e-6);
  assert.equal(e.buttons.left_grip, 100);
});

test('no extrapolation past the newest tick, the oldest before the first; duplicates ignored', () => {
  const b = new EntryBuffer();
  b.push(5, entry(0, 0));
  b.push(6, entry(2, 0));
  b.push(6, entry(9, 0));
  assert.equal(b.sample(9).root_position[0], 2);
  assert.equal(b.sample(1).root_position[0], 0);
  assert.equal(b.sample(null).root_position[0], 2);
  assert.equal(b.latest().root_position[0], 2);
});

test('a tick going backwards (server restarted) starts the buffer over', () => {
  const b = new EntryBuffer();
  b.push(500, entry(0, 0));
  b.push(501, entry(1, 0));
  b.push(3, entry(7, 0));
  assert.equal(b.items.length, 1);
  assert.equal(b.sample(2.5).root_position[0], 7);
});

test('the clock follows the least delayed arrival and renders a little in the past', () => {
  const c = new SnapshotClock();
  c.reset(50);  // 20 ms per tick
  // Ticks 100..109 arriving with 5..15 ms of jitter after 1000 ms of offset.
  for (let i = 0; i < 10; i++) c.observe(100 + i, 1000 + (100 + i) * 20 + 5 + (i % 3) * 5);
  const t = c.renderTick(1000 + 110 * 20 + 5, 2);
  assert.ok(Math.abs(t - 108) < 0.3, `render tick ${t}`);
  c.observe(1, 99999);  // restart: the offset starts over
  assert.ok(Math.abs(c.renderTick(99999, 0) - 1) < 1e-9);
});
