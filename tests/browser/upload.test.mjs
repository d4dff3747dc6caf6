// Bringing your own avatar from the web client (issue 16): page A uploads a corpus file through
// the join screen's "Use your own avatar" button, sees it turning in the preview with a marker at
// each recognised bone (left, right and centre in their colours) and the report in words, joins
// wearing it, and page B, which loaded before the upload, shows A in that avatar (after asking the
// server for that one entry, once). A non-humanoid is refused with the server's reason on the join screen.
// Needs the shared corpus (run.mjs skips without it).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { createHmac } from 'node:crypto';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { startServer, launchBrowser, waitConnected, waitFor, state, outPath, roomName, sleep, REPO } from './helpers.mjs';
import { decodePng } from './png.mjs';

const CORPUS = process.env.EMBODY_CORPUS || path.resolve(REPO, '../shared/corpus');
const KNIGHT = path.join(CORPUS, 'avatars/kaykit_knight.glb');
const FOX = path.join(CORPUS, 'avatars/khr_fox_negative_bevy.glb');
// bone-markers.js MARKER_COLOURS (unlit, so drawn as they are)
const MARKER_RGB = { left: [0xff, 0x9f, 0x1c], right: [0x2e, 0xc4, 0xf1], centre: [0xf0, 0x37, 0xa5] };

// Pixels of each marker colour in a PNG (within a small distance: the spheres' antialiased rims).
function markerPixels(file) {
  const img = decodePng(readFileSync(file));
  const counts = { left: 0, right: 0, centre: 0 };
  for (let i = 0; i < img.data.length; i += 4) {
    for (const [side, [r, g, b]] of Object.entries(MARKER_RGB)) {
      if (Math.abs(img.data[i] - r) + Math.abs(img.data[i + 1] - g) + Math.abs(img.data[i + 2] - b) < 40) counts[side]++;
    }
  }
  return counts;
}

// Chooses `file` in the file picker that the button opens (the path a person takes).
async function chooseThroughButton(page, file) {
  const [chooser] = await Promise.all([page.waitForEvent('filechooser'), page.click('#upload-button')]);
  await chooser.setFiles(file);
}

const upload = (page) => page.evaluate(() => window.embody.upload);

test('upload: own avatar through the join screen, previewed with its bones, worn and seen by a peer', { timeout: 150000 }, async () => {
  const t0 = Date.now();
  const step = (what) => console.log(`${((Date.now() - t0) / 1000).toFixed(1)} s: ${what}`);
  // A folder of its own for the uploads: the repository's data/ stays as it was (and the next
  // run uploads afresh: 201, not 200).
  const data = mkdtempSync(path.join(tmpdir(), 'embody-upload-data-'));
  const server = await startServer({ args: ['--data', data] });
  const browser = await launchBrowser();
  try {
    const room = roomName('up');
    step('B joins before anything is uploaded');
    const b = await browser.newPage();
    let catalogFetchesB = 0;
    const entryFetchesB = [];
    b.on('request', (r) => {
      const p = new URL(r.url()).pathname;
      if (r.method() !== 'GET') return;
      if (p === '/api/avatars') catalogFetchesB++;
      else if (p.startsWith('/api/avatars/')) entryFetchesB.push(decodeURIComponent(p.slice('/api/avatars/'.length)));
    });
    await b.goto(`${server.url}/?room=${room}&name=Bea&avatar=embody_blender_a`);
    const sb = await waitConnected(b);
    assert.equal(catalogFetchesB, 1);

    const a = await browser.newPage({ viewport: { width: 960, height: 760 } });  // the whole panel with its report
    await a.goto(`${server.url}/?name=Ari`);
    await a.waitForSelector('#join:not([hidden])');
    assert.equal((await upload(a)).status, 'idle');

    step('a refusal: the fox is not a humanoid');
    await chooseThroughButton(a, FOX);
    const refused = await waitFor(() => upload(a).then((u) => (u.status === 'refused' ? u : null)), { timeout: 20000, what: 'the refusal' });
    assert.equal(refused.code, 'not_humanoid');
    assert.equal(refused.httpStatus, 422);
    assert.match(refused.message, /^not a humanoid: /, 'the server\'s own message');
    assert.equal(await a.textContent('#join-message'), `Not accepted: ${refused.message} (not_humanoid)`);
    assert.equal(await a.isHidden('#upload-report'), true);

    step('the knight: uploaded, previewed with markers and the report');
    await chooseThroughButton(a, KNIGHT);
    const up = await waitFor(() => upload(a).then((u) => (u.status === 'ready' ? u : u.status === 'refused' ? Promise.reject(new Error(u.message)) : null)),
      { timeout: 40000, what: 'the upload and its preview' });
    console.log(`upload ${up.bytes} bytes: answered ${up.httpStatus} in ${up.uploadMs} ms, preview loaded in ${up.previewMs} ms; markers ${JSON.stringify(up.markers)}`);
    assert.match(up.id, /^[0-9a-f]{24}$/);
    assert.equal(up.httpStatus, 201);
    assert.equal(up.file, 'kaykit_knight.glb');
    assert.ok(up.markers.left > 0 && up.markers.right > 0 && up.markers.centre > 0, JSON.stringify(up.markers));
    const entry = await a.evaluate(async (id) => (await (await fetch('/api/avatars')).json()).find((e) => e.id === id), up.id);
    assert.equal(entry.name, 'kaykit_knight', '?name= is the file name without its extension');
    assert.equal(entry.uploaded, true);
    const slots = Object.keys(entry.bones);
    assert.equal(up.markers.left + up.markers.right + up.markers.centre, slots.length, 'one marker per recognised slot');
    assert.equal(up.markers.left, slots.filter((s) => s.startsWith('left')).length);
    assert.equal(await a.inputValue('#join-avatar'), up.id, 'the upload is selected');
    assert.equal(await a.textContent('#join-message'), '');
    const report = await a.textContent('#upload-report');
    assert.match(report, new RegExp(`${slots.length} of 31 body slots found: torso \\d/5, arms \\d/8, hands/fingers \\d+/10, legs \\d/4, feet/toes \\d/4`));
    assert.match(report, /Not found \(\d+\):.*neck: /, 'report.not_found, in words');
    assert.match(report, /Warnings \(\d+\):/);
    // The markers are on the screen, not only in the scene: each colour is in the preview, held
    // still a little past facing the camera for the picture.
    await a.evaluate(() => { window.embody.previewTurning = false; });
    await sleep(500);
    const previewShot = outPath('upload-preview.png');
    await a.locator('#join').screenshot({ path: previewShot });
    const seen = markerPixels(previewShot);
    console.log(`marker pixels in the preview: ${JSON.stringify(seen)}`);
    for (const side of ['left', 'right', 'centre']) assert.ok(seen[side] > 10, `${side} markers not visible: ${JSON.stringify(seen)}`);

    await a.evaluate(() => { window.embody.previewTurning = true; });

    step('A joins wearing it');
    await a.fill('#join-room', room);
    await a.click('#join-button');
    const sa = await waitConnected(a);
    assert.equal(sa.avatars[sa.id].avatar, up.id);

    step('B sees A in the uploaded avatar');
    const seenByB = await waitFor(() => b.evaluate((id) => {
      const av = window.embody.avatars[id];
      return av && av.model === av.avatar && av.visible && av.hands.right ? av : null;
    }, sa.id), { timeout: 30000, what: 'A in the uploaded avatar on page B' });
    assert.equal(seenByB.avatar, up.id);
    assert.equal(seenByB.model, up.id, 'the uploaded model is loaded, not the default');
    const sB = await state(b);
    assert.deepEqual(sB.catalogLookups, [up.id], 'B asked about the unknown id');
    assert.equal(catalogFetchesB, 1, 'the catalog fetched once, at load');
    assert.deepEqual(entryFetchesB, [up.id], 'and the new id\'s entry once, no more');
    assert.ok(sB.catalog.includes(up.id));
    assert.ok(await b.$(`#hud-avatar option[value="${up.id}"]`), 'B may now pick it too');
    await sleep(1500);
    const roomShot = outPath('upload-room.png');
    await b.screenshot({ path: roomShot });
    console.log(`screenshots: ${previewShot}, ${roomShot}; B is ${sb.id}, A is ${sa.id}`);
  } finally {
    await browser.close();
    await server.stop();
    rmSync(data, { recursive: true, force: true });
  }
});

// An HS256 token as the server checks it (server/session/jwt.cpp): sub, rooms, exp, and upload.
function token(secret, claims) {
  const b64 = (x) => Buffer.from(JSON.stringify(x)).toString('base64url');
  const input = `${b64({ alg: 'HS256', typ: 'JWT' })}.${b64({ sub: 'ari', rooms: ['*'], exp: Math.floor(Date.now() / 1000) + 600, ...claims })}`;
  return `${input}.${createHmac('sha256', secret).update(input).digest('base64url')}`;
}

test('upload with --auth-secret: the page\'s ?token= goes with it', { timeout: 90000 }, async () => {
  const data = mkdtempSync(path.join(tmpdir(), 'embody-upload-data-'));
  const secret = 'upload-test-secret';
  const server = await startServer({ args: ['--data', data, '--auth-secret', secret] });
  const browser = await launchBrowser();
  try {
    const page = await browser.newPage();
    // A token without the upload claim: the server's 403 on the join screen.
    await page.goto(`${server.url}/?name=Ari&token=${token(secret, {})}`);
    await page.waitForSelector('#join:not([hidden])');
    await chooseThroughButton(page, KNIGHT);
    const refused = await waitFor(() => upload(page).then((u) => (u.status === 'refused' ? u : null)), { timeout: 20000, what: 'the 403' });
    assert.deepEqual([refused.httpStatus, refused.code], [403, 'forbidden']);
    assert.match(await page.textContent('#join-message'), /does not allow uploading.*\(forbidden\)/);
    // With "upload": true it is accepted.
    await page.goto(`${server.url}/?name=Ari&token=${token(secret, { upload: true })}`);
    await page.waitForSelector('#join:not([hidden])');
    await chooseThroughButton(page, KNIGHT);
    const up = await waitFor(() => upload(page).then((u) => (u.status === 'ready' || u.status === 'refused' ? u : null)), { timeout: 40000, what: 'the upload' });
    assert.equal(up.status, 'ready', up.message ?? '');
    assert.equal(up.httpStatus, 201);
  } finally {
    await browser.close();
    await server.stop();
    rmSync(data, { recursive: true, force: true });
  }
});
