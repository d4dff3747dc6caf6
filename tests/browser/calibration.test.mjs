// The VR calibration step (issue 17) in the real page: on the desktop there is none; entering VR
// on an emulated Quest 3 (IWER) with the arms down asks for a T and, after 20 s without one, gives
// up with nothing sent; Recalibrate asks again, and a T held with the headset at 1.685 m and the
// controllers 1.56 m apart sends calibrate {height 1.685 / 0.936, arm span 1.56 + 2 * 0.108 *
// height} (within 1 cm), not before the T was held a second, and the prompt goes away. The server
// then scales the avatar to it: the page joined with hello.height 1.5, so the snapshots' scale
// grows by 1.8 / 1.5.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  startServer, launchBrowser, waitConnected, waitAvatars, waitFor, state, roomName, sleep, outPath,
} from './helpers.mjs';

const HELLO_HEIGHT = 1.5;
const EYE = 1.685;                                  // headset height in the tracking space
const ARMS_DOWN = { left: [-0.2, 0.85, -0.05], right: [0.2, 0.85, -0.05] };
const T = { left: [-0.78, 1.45, -0.1], right: [0.78, 1.45, -0.1] };  // 1.56 m apart, level
const HEIGHT = EYE / 0.936;                         // 1.800 m
const ARM_SPAN = 1.56 + 2 * 0.108 * HEIGHT;         // 1.949 m

// Headset and both controllers (identity orientations: the grip-to-wrist offset is the same on
// both sides, so the wrists are as far apart and as level as the controllers).
async function setPose(page, { left, right }) {
  await page.evaluate(([eye, l, r]) => {
    const d = window.__xrDevice;
    d.position.set(0, eye, 0);
    d.quaternion.set(0, 0, 0, 1);
    d.controllers.left.position.set(...l);
    d.controllers.left.quaternion.set(0, 0, 0, 1);
    d.controllers.right.position.set(...r);
    d.controllers.right.quaternion.set(0, 0, 0, 1);
    d.notifyStateChange?.();
  }, [EYE, left, right]);
}

const calibration = (page) => page.evaluate(() => window.embody.calibration);
const ownScale = (page) => page.evaluate(() => window.embody.avatars[window.embody.id]?.scale ?? null);

// The own avatar's scale once two readings 300 ms apart agree.
async function settledScale(page, what) {
  let prev = null;
  return waitFor(async () => {
    await sleep(300);
    const s = await ownScale(page);
    const still = s !== null && prev !== null && Math.abs(s - prev) < 1e-4;
    prev = s;
    return still ? s : null;
  }, { timeout: 10000, interval: 0, what });
}

test('VR calibration: skipped after 20 s without a T; a held T sends calibrate and rescales the avatar', { timeout: 110000 }, async () => {
  const server = await startServer();
  const browser = await launchBrowser();
  try {
    const room = roomName('calibration');
    const page = await browser.newPage({ emulateQuest: true });
    await page.goto(`${server.url}/?room=${room}&name=Tess&avatar=embody_mixamo_t&height=${HELLO_HEIGHT}&mirror=0`);
    await waitConnected(page);
    await waitAvatars(page, 1);
    const desktop = await calibration(page);
    assert.deepEqual(desktop, { phase: 'off', sent: null, overlay: false }, 'no calibration step on the desktop');
    assert.equal(await page.isVisible('#recalibrate'), false, 'no Recalibrate button on the desktop');
    const scaleBefore = await settledScale(page, 'the scale from hello.height');

    // Entering VR with the arms down: asked, nothing found.
    await setPose(page, ARMS_DOWN);
    await page.click('#enter-vr');
    const entered = Date.now();
    await waitFor(() => state(page).then((s) => s.mode === 'vr'), { timeout: 10000, what: 'VR' });
    await waitFor(() => calibration(page).then((c) => c.phase === 'waiting' && c.overlay), { timeout: 5000, what: 'the T prompt' });
    assert.equal(await page.isVisible('#recalibrate'), true, 'Recalibrate offered in VR');
    await sleep(2000);
    assert.deepEqual(await calibration(page), { phase: 'waiting', sent: null, overlay: true }, 'arms down are no T');
    await page.screenshot({ path: outPath('calibration-prompt.png') });  // the prompt as the headset shows it

    // The automatic skip: prompt gone, nothing sent.
    await waitFor(() => calibration(page).then((c) => c.phase === 'skipped'), { timeout: 30000, interval: 250, what: 'the skip' });
    const skippedAfter = (Date.now() - entered) / 1000;
    assert.ok(skippedAfter >= 19.5, `skipped after ${skippedAfter.toFixed(1)} s`);
    assert.deepEqual(await calibration(page), { phase: 'skipped', sent: null, overlay: false });
    assert.equal(await ownScale(page), scaleBefore, 'no calibrate: the scale stays');

    // Recalibrate, then a T held still.
    // IWER's runtime covers the page with its own canvas in VR (as a headset hides it): the button
    // is pressed from script.
    await page.evaluate(() => document.getElementById('recalibrate').click());
    await waitFor(() => calibration(page).then((c) => c.phase === 'waiting' && c.overlay), { timeout: 5000, what: 'the prompt again' });
    await setPose(page, T);
    const held = Date.now();
    await waitFor(() => calibration(page).then((c) => c.phase === 'holding' || c.phase === 'done'), { timeout: 5000, interval: 20, what: 'the T seen' });
    const done = await waitFor(() => calibration(page).then((c) => (c.phase === 'done' ? c : null)), { timeout: 8000, interval: 20, what: 'calibrated' });
    const tookMs = Date.now() - held;
    console.log(`calibrated after ${tookMs} ms of T: sent ${JSON.stringify(done.sent)} (expected height ${HEIGHT.toFixed(3)}, arm span ${ARM_SPAN.toFixed(3)}); ` +
      `skipped after ${skippedAfter.toFixed(1)} s`);
    assert.ok(tookMs >= 1000, `done after ${tookMs} ms: the T must be held a second`);
    assert.ok(done.sent, 'a calibrate was sent');
    assert.ok(Math.abs(done.sent.height - HEIGHT) <= 0.01, `height ${done.sent.height} vs ${HEIGHT}`);
    assert.ok(Math.abs(done.sent.arm_span - ARM_SPAN) <= 0.01, `arm span ${done.sent.arm_span} vs ${ARM_SPAN}`);
    assert.equal(done.overlay, true, '"Calibrated" shows for a moment');
    await waitFor(() => calibration(page).then((c) => !c.overlay), { timeout: 5000, what: 'the prompt to hide' });

    // The server took it: the avatar's scale follows the height (hello said 1.5 m).
    const want = scaleBefore * done.sent.height / HELLO_HEIGHT;
    const scaleAfter = await waitFor(async () => {
      const s = await ownScale(page);
      return Math.abs(s - want) <= want * 0.005 ? s : null;
    }, { timeout: 5000, what: `the scale ${want.toFixed(4)} (was ${scaleBefore.toFixed(4)})` });
    console.log(`own avatar scale ${scaleBefore.toFixed(4)} -> ${scaleAfter.toFixed(4)}`);
    // Holding the T longer sends nothing more (the step is over).
    await sleep(1500);
    assert.deepEqual((await calibration(page)).sent, done.sent);
    assert.equal((await calibration(page)).phase, 'done');
  } finally {
    await browser.close();
    await server.stop();
  }
});
