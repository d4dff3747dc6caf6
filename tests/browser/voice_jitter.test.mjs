// The voice playout schedule (assets/web/js/voice-jitter.js) on made-up arrivals: no browser.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { VoiceJitter, FRAME_SECONDS } from '../../assets/web/js/voice-jitter.js';

const CAPTURE0 = 4294967000;  // capture_ms close to the u32 wrap: the schedule must not care

// Packets of one talkspurt, 20 ms apart at the speaker, arriving with the given extra delays (s)
// on top of a 30 ms transit; -> the start times (null: not played).
function run(jitter, delays, { seq0 = 65530, t0 = 100 } = {}) {
  return delays.map((d, i) => jitter.schedule((seq0 + i) & 0xffff, (CAPTURE0 + i * 20) >>> 0, t0 + i * FRAME_SECONDS + 0.03 + d));
}

test('a steady stream plays back to back at the smallest delay', () => {
  const j = new VoiceJitter();
  const at = run(j, new Array(50).fill(0));
  for (let i = 1; i < at.length; i++) assert.ok(Math.abs(at[i] - at[i - 1] - FRAME_SECONDS) < 1e-9, `packet ${i} not 20 ms after ${i - 1}`);
  assert.ok(Math.abs(at[0] - (100.03 + j.minDelay)) < 1e-9, `first at ${at[0]}`);
  assert.equal(j.late, 0);
  assert.equal(j.delay, j.minDelay);
});

test('bursts raise the delay at the next talkspurt, never mid-spurt, within the range', () => {
  const j = new VoiceJitter();
  // Every third packet 60 ms late (the snapshot bursts of a busy page).
  const at = run(j, Array.from({ length: 60 }, (_, i) => (i % 3 === 2 ? 0.06 : 0)));
  const late = at.filter((t, i) => t !== null && t < 100 + i * FRAME_SECONDS + 0.03 + (i % 3 === 2 ? 0.06 : 0));
  assert.equal(late.length, 0, 'nothing starts before it arrived');
  // A new talkspurt one second later (seq +1, capture +1 s) is anchored with the larger delay.
  const t = 102;
  const first = j.schedule(60 - 6, (CAPTURE0 + 60 * 20 + 1000) >>> 0, t);
  assert.ok(j.delay > 0.06 && j.delay <= j.maxDelay, `delay ${j.delay}`);
  assert.ok(first >= t, 'plays after it arrived');
});

test('a lost packet leaves its slot silent; a duplicate or an old one is not played', () => {
  const j = new VoiceJitter();
  const a = j.schedule(10, 1000, 5);
  const b = j.schedule(12, 1040, 5.04);  // 11 lost
  assert.ok(Math.abs(b - a - 2 * FRAME_SECONDS) < 1e-9);
  assert.equal(j.schedule(12, 1040, 5.05), null);
  assert.equal(j.schedule(11, 1020, 5.05), null);
  assert.equal(j.dropped, 2);
});

test('a packet too late for its slot starts the spurt again after it arrived', () => {
  const j = new VoiceJitter();
  const a = j.schedule(1, 0, 10);
  const b = j.schedule(2, 20, 10 + 0.3);  // 300 ms late: far past its slot
  assert.ok(b >= 10.3, `b at ${b}`);
  assert.ok(b > a + FRAME_SECONDS);
  assert.equal(j.late, 1);
  assert.ok(j.delay <= j.maxDelay);
});
