// Hand tracking end to end: page A enters VR with IWER emulating hands (its primary input switched
// from controllers to hands), holds its right hand in IWER's pinch pose, and page B (desktop) must
// see A's avatar pinch: A's thumb tip near A's index tip, in the bones B posed from the curls the
// server relayed (the snapshot's hands block and the catalog's finger rig). With the hand relaxed
// the two tips must be well apart again: a pinch on one page is seen as a pinch on the other.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  startServer, launchBrowser, waitFor, state, distance, roomName, sleep, openQuestAndDesktop,
} from './helpers.mjs';

const HAND = [0.2, 1.3, -0.3];   // emulated right hand, tracking space (headset at 1.6 m)

async function setHand(page, poseId) {
  await page.evaluate(([x, y, z, id]) => {
    const d = window.__xrDevice;
    d.primaryInputMode = 'hand';
    d.hands.right.position.set(x, y, z);
    d.hands.right.poseId = id;
    d.notifyStateChange?.();
  }, [...HAND, poseId]);
}

// A's right hand as B draws it: the thumb and index tips and the hand's length (wrist to the
// middle fingertip), once B has A's hands block with the right hand tracked.
async function rightHandOnB(b, id) {
  return b.evaluate((i) => {
    const a = window.embody.avatars[i];
    const f = a?.fingers?.right;
    if (!f?.thumb || !f?.index || !a.hands.right || !(a.curls && a.curls.flags & 2)) return null;
    return { thumb: f.thumb, index: f.index, middle: f.middle ?? f.index, wrist: a.hands.right, curls: a.curls.right };
  }, id);
}

// The thumb-index gap as a share of the hand's length, once it stops changing.
async function settledGap(b, id, what) {
  let prev = null;
  return waitFor(async () => {
    await sleep(300);
    const h = await rightHandOnB(b, id);
    if (!h) return null;
    const gap = distance(h.thumb, h.index) / distance(h.wrist, h.middle);
    const still = prev !== null && Math.abs(prev - gap) < 0.01;
    prev = gap;
    return still ? { gap, curls: h.curls } : null;
  }, { timeout: 15000, interval: 0, what });
}

test('hand tracking (IWER): B sees A pinch, and not when A\'s hand is relaxed', { timeout: 100000 }, async () => {
  const server = await startServer();
  const browser = await launchBrowser();
  try {
    const room = roomName('hands');
    const { a, b, sa } = await openQuestAndDesktop(browser, server, room);
    await a.click('#enter-vr');
    await waitFor(() => state(a).then((s) => s.mode === 'vr'), { timeout: 10000, what: 'A in VR' });
    await a.evaluate(() => { window.embody.mirror = false; });
    await b.evaluate(() => { window.embody.mirror = false; });

    await setHand(a, 'pinch');
    const pinch = await settledGap(b, sa.id, 'A\'s pinching hand on B');
    await setHand(a, 'default');
    const relaxed = await settledGap(b, sa.id, 'A\'s relaxed hand on B');
    console.log(`B sees A's thumb-index gap at ${(pinch.gap * 100).toFixed(1)}% of the hand pinching ` +
      `(curls ${JSON.stringify(pinch.curls)}), ${(relaxed.gap * 100).toFixed(1)}% relaxed (${JSON.stringify(relaxed.curls)})`);
    assert.ok(pinch.curls[1][0] > 150, `the index's knuckle curls in the pinch: ${pinch.curls[1]}`);
    assert.ok(pinch.gap < 0.25, `the thumb tip is ${(pinch.gap * 100).toFixed(1)}% of the hand from the index tip`);
    assert.ok(relaxed.gap > pinch.gap + 0.15, `relaxed ${relaxed.gap} vs pinch ${pinch.gap}`);
  } finally {
    await browser.close();
    await server.stop();
  }
});
