// Two pages in one room; page A enters VR on an emulated Meta Quest 3 (IWER) and moves its right
// controller 30 cm; page B's copy of A's right hand must follow within a second. Screenshots of
// both pages are saved and must show both avatars.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  startServer, launchBrowser, waitFor, state, distance, outPath, roomName, sleep,
  assertShowsTwoAvatars, openQuestAndDesktop,
} from './helpers.mjs';

const START = [0.25, 1.4, -0.35];   // emulated right controller, tracking space (headset at 1.6 m)
const MOVE = [0, -0.3, 0];          // 30 cm down

async function setRightController(page, p) {
  await page.evaluate(([x, y, z]) => {
    window.__xrDevice.controllers.right.position.set(x, y, z);
    window.__xrDevice.notifyStateChange?.();
  }, p);
}

const handOf = (page, id) => page.evaluate((i) => window.embody.avatars[i]?.hands.right ?? null, id);
const setMirror = (page, on) => page.evaluate((m) => { window.embody.mirror = m; }, on);

// Waits until the hand stops moving (two readings 250 ms apart within 3 mm).
async function settled(page, id, timeout = 8000) {
  let prev = await handOf(page, id);
  return waitFor(async () => {
    await sleep(250);
    const h = await handOf(page, id);
    const still = prev && h && distance(prev, h) < 0.003;
    prev = h;
    return still ? h : null;
  }, { timeout, interval: 0, what: 'the hand to settle' });
}

test('VR (IWER Quest 3): B sees A\'s right hand move 30 cm within a second', { timeout: 90000 }, async () => {
  const server = await startServer();
  const browser = await launchBrowser();
  try {
    const room = roomName('vr');
    const { a, b, sa, sb } = await openQuestAndDesktop(browser, server, room);
    assert.notEqual(sa.id, sb.id);
    assert.equal((await state(a)).xrSupported, true, 'IWER offers immersive-vr');

    await a.click('#enter-vr');
    await waitFor(() => state(a).then((s) => s.mode === 'vr'), { timeout: 10000, what: 'A in VR' });
    // Software GL on a shared CI machine is slow: the timed part runs without the mirror (which
    // doubles the rendering), the screenshots with it.
    await setMirror(a, false);
    await setMirror(b, false);
    await setRightController(a, START);
    // B sees A solved from the headset's poses (tracked flags set) and the hand comes to rest.
    await waitFor(() => state(b).then((s) => (s.avatars[sa.id]?.flags & 7) === 7), { timeout: 10000, what: 'A tracked on B' });
    const before = await settled(b, sa.id);

    const target = START.map((v, i) => v + MOVE[i]);
    const t0 = Date.now();
    await setRightController(a, target);
    let moved = 0;
    await waitFor(async () => {
      const h = await handOf(b, sa.id);
      moved = distance(before, h);
      return Math.abs(moved - 0.3) <= 0.03;
    }, { timeout: 3000, interval: 10, what: 'B\'s copy of A\'s hand to move 30 cm' });
    const elapsed = Date.now() - t0;
    const rates = await Promise.all([a, b].map((p) => p.evaluate(() => [window.embody.frameRate, window.embody.latencyMs])));
    console.log(`B saw A's right hand move ${(moved * 100).toFixed(1)} cm after ${elapsed} ms ` +
      `(A: ${rates[0][0]} XR frames/s, ack latency ${Math.round(rates[0][1])} ms; B: ${rates[1][0]} frames/s)`);
    assert.ok(elapsed <= 1000, `took ${elapsed} ms`);
    const after = await settled(b, sa.id);
    const total = distance(before, after);
    assert.ok(Math.abs(total - 0.3) <= 0.03, `the hand came to rest ${(total * 100).toFixed(1)} cm from where it was`);
    // A's own view of its hand agrees with B's (same snapshots, same FK).
    const own = await settled(a, sa.id);
    assert.ok(distance(own, after) < 0.02, `A's own hand ${own} vs B's copy ${after}`);

    await setMirror(a, true);
    await setMirror(b, true);
    await sleep(1500);
    const shotA = await assertShowsTwoAvatars(a, outPath('vr-page-a.png'), ['embody_mixamo_t', 'embody_blender_a']);
    const shotB = await assertShowsTwoAvatars(b, outPath('vr-page-b.png'), ['embody_mixamo_t', 'embody_blender_a']);
    console.log(`screenshots ${outPath('vr-page-a.png')} ${JSON.stringify(shotA)}, ${outPath('vr-page-b.png')} ${JSON.stringify(shotB)}`);
  } finally {
    await browser.close();
    await server.stop();
  }
});
