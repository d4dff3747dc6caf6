// Desktop mode (no WebXR emulation): the join screen, walking with the keyboard, a hand that follows
// the mouse, first-person hidden head, the mirror toggle, the status line, and a clear message
// when the server refuses.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  startServer, launchBrowser, waitConnected, waitAvatars, waitFor, state, status, distance, outPath, roomName, sleep,
  assertShowsTwoAvatars,
} from './helpers.mjs';

const rootOf = (page, id) => page.evaluate((i) => window.embody.avatars[i]?.root_position ?? null, id);
const handOf = (page, id) => page.evaluate((i) => window.embody.avatars[i]?.hands.right ?? null, id);

test('desktop mode: join screen, WASD, mouse hand, mirror, refusals', { timeout: 90000 }, async () => {
  const t0 = Date.now();
  const step = (what) => console.log(`${((Date.now() - t0) / 1000).toFixed(1)} s: ${what}`);
  const server = await startServer();
  const browser = await launchBrowser();
  try {
    const room = roomName('desk');
    step('loading');
    // Both pages load at once (software GL on a shared machine makes loading the slow part).
    // A's link names a room the server refuses: a clear message and the error status, on the join
    // screen, where A then corrects it.
    const [a, b] = [await browser.newPage(), await browser.newPage()];
    await Promise.all([
      a.goto(`${server.url}/?room=${encodeURIComponent('no spaces!')}&name=Ada`),
      b.goto(`${server.url}/?room=${room}&name=Bo&avatar=embody_blender_a`),
    ]);
    await waitFor(() => status(a).then((st) => st === 'error'), { timeout: 15000, what: 'error status' });
    assert.match(await a.textContent('#join-message'), /Room names are 1-64 letters.*bad_room_name/);
    assert.match(await a.textContent('#status'), /error: .*bad_room_name/);
    // Page A comes through the join screen: name, room, avatar from the catalog with a preview.
    step('join screen');
    await a.waitForSelector('#join:not([hidden])');
    const options = await a.$$eval('#join-avatar option', (os) => os.map((o) => o.value));
    assert.deepEqual(options.sort(), ['embody_blender_a', 'embody_compact_zup', 'embody_mixamo_t', 'kaykit_knight', 'quaternius_adventurer']);
    assert.equal(await a.inputValue('#join-name'), 'Ada', 'the join screen keeps what the link said');
    await a.fill('#join-room', room);
    await a.selectOption('#join-avatar', 'embody_compact_zup');
    await sleep(500);
    await a.screenshot({ path: outPath('desktop-join-screen.png') });
    await a.click('#join-button');
    const sa = await waitConnected(a);
    assert.equal(sa.mode, 'desktop');
    assert.equal(sa.xrSupported, false, 'headless Chromium has no immersive-vr without the emulator');
    assert.equal(await a.isHidden('#enter-vr'), true);
    const url = new URL(a.url());
    assert.equal(url.searchParams.get('room'), room, 'the address is a link to the room');
    assert.equal(url.searchParams.get('name'), 'Ada');

    step('Page B joins at once');
    // Page B joins at once from a shared link.
    const sb = await waitConnected(b);
    await waitAvatars(a, 2);
    await waitAvatars(b, 2);
    const sA = await state(a);
    assert.equal(sA.peers.length, 1);
    assert.equal(sA.peers[0].name, 'Bo');
    assert.equal(sA.avatars[sa.id].headHidden, true, 'own head hidden in first person');
    assert.equal(sA.avatars[sb.id].headHidden, false);
    assert.ok(Object.keys(sA.avatars[sb.id].bones).length >= 15, 'decoded bones by slot');
    assert.match(await a.textContent('#status'), /connected · room .* · 2 users · latency/);
    await waitFor(() => state(a).then((s) => s.latencyMs > 0), { timeout: 5000, what: 'latency from ack_seq' });

    step('Walking:');
    // Walking: W for a second moves A's avatar (as B sees it) forward by about a metre.
    await a.evaluate(() => { window.embody.mirror = false; });
    await b.evaluate(() => { window.embody.mirror = false; });
    const r0 = await rootOf(b, sa.id);
    await a.focus('#view');
    await a.keyboard.down('KeyW');
    await sleep(1000);
    await a.keyboard.up('KeyW');
    const r1 = await waitFor(async () => {
      const r = await rootOf(b, sa.id);
      return distance(r0, r) > 0.5 ? r : null;
    }, { timeout: 5000, what: 'A to walk' });
    console.log(`A walked ${distance(r0, r1).toFixed(2)} m`);

    step('The right hand follows');
    // The right hand follows the mouse: from low right to high left of the view.
    await a.mouse.move(700, 450);
    await sleep(800);
    const h0 = await handOf(b, sa.id);
    await a.mouse.move(300, 150);
    const h1 = await waitFor(async () => {
      const h = await handOf(b, sa.id);
      return distance(h0, h) > 0.15 ? h : null;
    }, { timeout: 5000, what: 'the hand to follow the mouse' });
    console.log(`A's hand moved ${distance(h0, h1).toFixed(2)} m with the mouse`);
    assert.ok(h1[1] > h0[1], 'the hand went up with the cursor');

    step('The mirror toggle');
    // The mirror toggle (button) and the screenshots with it on.
    await a.evaluate(() => { window.embody.mirror = true; });
    await b.click('#mirror-toggle');
    assert.equal((await state(b)).mirror, true);
    await a.keyboard.down('KeyS');  // walk back to the spawn point, in front of the mirror
    await sleep(1000);
    await a.keyboard.up('KeyS');
    await sleep(1500);
    await assertShowsTwoAvatars(b, outPath('desktop-page-b.png'), ['embody_compact_zup', 'embody_blender_a']);
    await b.click('#mirror-toggle');
    assert.equal((await state(b)).mirror, false);

    step('set_avatar');
    // Changing avatar from the HUD: everyone (B included) sees the new body.
    await b.selectOption('#hud-avatar', 'embody_mixamo_t');
    for (const p of [a, b]) {
      await waitFor(() => p.evaluate((id) => {
        const av = window.embody.avatars[id];
        return av && av.avatar === 'embody_mixamo_t' && av.visible && av.hands.right;
      }, sb.id), { timeout: 15000, what: 'B in the new avatar' });
    }

    step('Leaving');
    // Leaving: the others see the user go.
    await b.click('#leave');
    await waitFor(() => state(a).then((s) => s.peers.length === 0 && Object.keys(s.avatars).length === 1),
      { timeout: 5000, what: 'B gone from A' });
  } finally {
    await browser.close();
    await server.stop();
  }
});
