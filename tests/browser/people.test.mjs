// A first run looks like people in a room (issue 16): two newcomers open the page with nothing in
// the link; the join screen offers each a bundled CC0 character (never a test mannequin), one
// keeps it, the other picks the other character, and each page shows both characters with their
// own models loaded. The screenshot (people-room.png) is the one a newcomer takes.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { startServer, launchBrowser, waitConnected, waitAvatars, waitFor, state, outPath, roomName, sleep } from './helpers.mjs';
import { decodePng } from './png.mjs';

test('first run: two newcomers are offered the characters and see each other', { timeout: 90000 }, async () => {
  const server = await startServer();
  const browser = await launchBrowser();
  try {
    const room = roomName('people');
    const [a, b] = [await browser.newPage(), await browser.newPage({ viewport: { width: 1280, height: 720 } })];
    await Promise.all([a.goto(`${server.url}/?name=Ada`), b.goto(`${server.url}/?name=Bo`)]);
    const catalog = await a.evaluate(async () => (await fetch('/api/avatars')).json());
    const defaults = catalog.filter((e) => e.default).map((e) => e.id);
    assert.equal(defaults.length, 1, 'the catalog names one default');
    const characters = catalog.filter((e) => !e.mannequin && !e.uploaded).map((e) => e.id).sort();
    assert.deepEqual(characters, ['kaykit_knight', 'quaternius_adventurer']);
    assert.ok(characters.includes(defaults[0]), `the default is a character, not a mannequin: ${defaults[0]}`);
    for (const p of [a, b]) {
      await p.waitForSelector('#join:not([hidden])');
      const offered = await p.inputValue('#join-avatar');
      assert.ok(characters.includes(offered), `the join screen offers a character, not ${offered}`);
      await p.fill('#join-room', room);
    }
    const aWears = await a.inputValue('#join-avatar');
    const bWears = characters.find((c) => c !== aWears);
    await b.selectOption('#join-avatar', bWears);
    await a.click('#join-button');
    await b.click('#join-button');
    const [sa, sb] = [await waitConnected(a), await waitConnected(b)];
    await waitAvatars(a, 2);
    await waitAvatars(b, 2);
    const wearing = { [sa.id]: aWears, [sb.id]: bWears };
    for (const p of [a, b]) {
      const shown = await waitFor(() => p.evaluate((want) => {
        const avs = window.embody.avatars;
        return Object.entries(want).every(([id, avatar]) => avs[id]?.avatar === avatar && avs[id].model === avatar && avs[id].visible)
          ? Object.fromEntries(Object.keys(want).map((id) => [id, avs[id].model])) : null;
      }, wearing), { timeout: 30000, what: 'both characters loaded on the page' });
      assert.deepEqual(shown, wearing);
    }
    // B, in front of the mirror, sees itself and Ada.
    await b.evaluate(() => { window.embody.mirror = true; });
    assert.equal((await state(b)).mirror, true);
    await sleep(1500);
    const shot = outPath('people-room.png');
    await b.screenshot({ path: shot });
    const img = decodePng(readFileSync(shot));
    const colours = new Set();
    for (let i = 0; i < img.data.length; i += 4 * 7) colours.add((img.data[i] >> 3) << 10 | (img.data[i + 1] >> 3) << 5 | (img.data[i + 2] >> 3));
    console.log(`screenshot ${shot}: ${colours.size} distinct colours (15-bit) in a sample`);
    assert.ok(colours.size > 50, `a blank or unlit screenshot? ${colours.size} colours`);
  } finally {
    await browser.close();
    await server.stop();
  }
});
