// Spatial voice (issue 18): two desktop pages in a room with Chromium's fake microphone playing a
// voice-like test signal. A turns its microphone on; B hears A (decoded energy well above
// silence), from A's side (the left/right output levels swap when B turns around), sees A's
// mouth open and the speaking mark on A's nameplate; the mouth-to-ear latency of every packet
// played is measured. Then B mutes A for itself, and A mutes its microphone: nobody hears A any
// more. A third page without WebCodecs still joins and sees the others, with voice off and a note.
// A wears godette.vrm (VRM 0.x, its blend shape `a` opens the mouth) from the shared corpus when
// it is there; else a bundled avatar (which has no mouth rig: only the mouth driver's value is
// checked).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, writeFileSync, readFileSync, existsSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { startServer, launchBrowser, waitConnected, waitAvatars, waitFor, outPath, roomName, sleep, REPO } from './helpers.mjs';

const CORPUS = process.env.EMBODY_CORPUS || path.resolve(REPO, '../shared/corpus');
const GODETTE = path.join(CORPUS, 'avatars/godette.vrm');

// A voice-like test signal, 48 kHz mono 16-bit: a 150 Hz fundamental (gliding a little) with
// harmonics up to 3 kHz, in "syllables" of 3 Hz (so the mouth opens and closes, and noise
// suppression does not take it for a steady noise). Chromium loops the file.
function writeVoiceWav(file, seconds = 4, rate = 48000) {
  const n = seconds * rate;
  const buf = Buffer.alloc(44 + n * 2);
  buf.write('RIFF', 0);
  buf.writeUInt32LE(36 + n * 2, 4);
  buf.write('WAVEfmt ', 8);
  buf.writeUInt32LE(16, 16);
  buf.writeUInt16LE(1, 20);   // PCM
  buf.writeUInt16LE(1, 22);   // mono
  buf.writeUInt32LE(rate, 24);
  buf.writeUInt32LE(rate * 2, 28);
  buf.writeUInt16LE(2, 32);
  buf.writeUInt16LE(16, 34);
  buf.write('data', 36);
  buf.writeUInt32LE(n * 2, 40);
  for (let i = 0; i < n; i++) {
    const t = i / rate;
    const f0 = 150 + 30 * Math.sin(2 * Math.PI * 0.5 * t);
    let s = 0;
    for (let h = 1; h <= 20; h++) s += Math.sin(2 * Math.PI * f0 * h * t + h) / h;
    const env = 0.55 + 0.45 * Math.sin(2 * Math.PI * 3 * t);
    buf.writeInt16LE(Math.round(Math.max(-1, Math.min(1, 0.3 * s * env)) * 32767), 44 + i * 2);
  }
  writeFileSync(file, buf);
}

const audio = (page) => page.evaluate(() => window.embody.audio);
const percentile = (sorted, p) => sorted[Math.min(sorted.length - 1, Math.floor(p * sorted.length))];

test('voice: B hears A from A\'s side, sees A\'s mouth move, and nobody hears A muted', { timeout: 90000 }, async () => {
  const t0 = Date.now();
  const step = (what) => console.log(`${((Date.now() - t0) / 1000).toFixed(1)} s: ${what}`);
  const dir = mkdtempSync(path.join(tmpdir(), 'embody-voice-'));
  const wav = path.join(dir, 'voice.wav');
  writeVoiceWav(wav);
  const server = await startServer();
  const browser = await launchBrowser({
    args: ['--use-fake-device-for-media-stream', '--use-fake-ui-for-media-stream', `--use-file-for-fake-audio-capture=${wav}`,
      '--autoplay-policy=no-user-gesture-required'],
  });
  const pages = {};  // for the report of a failure
  try {
    const room = roomName('voice');
    let avatarA = 'embody_mixamo_t';
    let withFace = false;
    if (existsSync(GODETTE)) {
      const r = await fetch(`${server.url}/api/avatars?name=godette`, {
        method: 'POST', headers: { 'Content-Type': 'model/gltf-binary' }, body: readFileSync(GODETTE),
      });
      assert.ok(r.ok, `upload of godette.vrm: ${r.status}`);
      avatarA = (await r.json()).id;
      withFace = true;
    } else {
      console.log(`no ${GODETTE}: A wears ${avatarA}, which has no mouth rig (only the mouth driver's value is checked)`);
    }

    step('A joins (the first spawn point, x = -0.75), then B (x = +0.75): A is on B\'s left');
    const a = await browser.newPage({ permissions: ['microphone'] });
    const b = await browser.newPage({ permissions: ['microphone'] });
    pages.a = a;
    pages.b = b;
    await a.goto(`${server.url}/?room=${room}&name=Alice&avatar=${avatarA}&mirror=0`);
    const sa = await waitConnected(a);
    await b.goto(`${server.url}/?room=${room}&name=Bob&avatar=embody_blender_a&mirror=0`);
    const sb = await waitConnected(b);
    await waitAvatars(a, 2, 30000);
    await waitAvatars(b, 2, 30000);
    const A = String(sa.id);
    for (const p of [a, b]) {
      const s = await audio(p);
      assert.equal(s.enabled, true, 'the server granted "voice"');
      assert.equal(s.microphone, false, 'the microphone starts off');
      assert.equal(s.context, 'running');
    }
    assert.equal(await a.textContent('#mic'), 'Mic: off');

    step('push-to-talk: holding T sends, letting go stops');
    await a.keyboard.down('KeyT');
    await waitFor(() => audio(a).then((s) => s.transmitting && s.sent > 0), { timeout: 10000, what: 'A sending while T is held' });
    await a.keyboard.up('KeyT');
    await waitFor(() => audio(a).then((s) => !s.transmitting), { what: 'A not sending after T' });

    step('A turns its microphone on: B hears A');
    await a.evaluate(() => { window.embody.microphone = true; });
    const heard = await waitFor(() => audio(b).then((s) => (s.played[A] > 50 && s.level[A] > 0.02 ? s : null)),
      { timeout: 15000, what: 'B playing A\'s voice above silence' });
    assert.equal(await a.textContent('#mic'), 'Mic: on');
    console.log(`B: received ${heard.received[A]}, played ${heard.played[A]} of A's packets, level ${heard.level[A].toFixed(3)}, jitter delay ${heard.delayMs[A]} ms`);

    step('from the left: A stands on B\'s left');
    const left = await waitFor(() => audio(b).then((s) => (s.output.left > 0.005 && s.output.left > 1.5 * s.output.right ? s.output : null)),
      { timeout: 10000, what: 'B\'s left channel louder than its right' });
    console.log(`B facing the mirror, A on its left: output RMS left ${left.left.toFixed(4)}, right ${left.right.toFixed(4)}, ratio ${(left.left / left.right).toFixed(2)}`);

    step('mouth-to-ear latency');
    // Over the packets played from now on (before the mirror below: turning it on stalls a page
    // on software GL for most of a second, which shows here as a talkspurt's worth of late packets).
    const from = await audio(b).then((s) => ({ latency: s.latency.length, transit: s.transit.length }));
    const lat = await waitFor(() => audio(b).then((s) => (s.latency.length >= from.latency + 200 ? s.latency.slice(from.latency) : null)),
      { timeout: 15000, what: '200 more packets played on B' });
    const sorted = [...lat].sort((x, y) => x - y);
    const median = percentile(sorted, 0.5);
    const p99 = percentile(sorted, 0.99);
    console.log(`voice latency: median ${median.toFixed(1)} ms, p99 ${p99.toFixed(1)} ms over ${sorted.length} packets (min ${sorted[0].toFixed(1)}, max ${sorted[sorted.length - 1].toFixed(1)})`);
    // Where it goes: capture to the snapshot's arrival on B (the sender's page, the server's
    // tick), the rest is B's decoding, playout delay and audio output.
    const transit = (await audio(b)).transit.slice(from.transit).sort((x, y) => x - y);
    console.log(`voice transit (capture to arrival on B): median ${percentile(transit, 0.5).toFixed(1)} ms, p99 ${percentile(transit, 0.99).toFixed(1)} ms`);
    assert.ok(sorted[0] > 0, `heard before it was captured? min ${sorted[0]} ms`);
    assert.ok(median < 400, `median latency ${median} ms`);
    assert.ok(p99 < 1000, `p99 latency ${p99} ms`);
    const late = (await audio(b)).late[A];
    console.log(`B: ${late} of A's packets missed their slot`);

    step('the mouth and the nameplate');
    const mouth = await waitFor(() => audio(b).then((s) => (s.mouth[A]?.open > 0.3 ? s.mouth[A] : null)),
      { timeout: 10000, what: 'A\'s mouth open on B' });
    console.log(`A's mouth on B: ${mouth.kind ?? 'no rig'}, open ${mouth.open.toFixed(2)}`);
    if (withFace) {
      assert.equal(mouth.kind, 'vrm0-a', 'godette opens its mouth with its VRM 0.x blend shape "a"');
      const weight = await waitFor(() => b.evaluate((id) => {
        // The largest influence of the face's morph target 5 (godette's "a") on A's model.
        let w = 0;
        window.embody.three.scene.getObjectByName(`avatar:${id}`)?.traverse((o) => {
          if (o.morphTargetInfluences?.length > 5) w = Math.max(w, o.morphTargetInfluences[5]);
        });
        return w > 0.3 ? w : null;
      }, avatarA), { timeout: 10000, what: 'godette\'s "a" morph target weight on B' });
      console.log(`godette's "a" morph target on B: ${weight.toFixed(2)}`);
    }
    const plate = await waitFor(() => b.evaluate(() => {
      let v = null;
      window.embody.three.scene.traverse((o) => { if (o.isSprite && o.userData.voice?.text === 'Alice') v = { ...o.userData.voice }; });
      return v?.speaking ? v : null;
    }), { what: 'the speaking mark on Alice\'s nameplate' });
    assert.equal(plate.muted, false);
    // A stands beside B, out of B's view: the mirror shows A talking (then off again: it halves
    // the frame rate on software GL).
    await b.evaluate(() => { window.embody.mirror = true; });
    await sleep(700);
    await b.screenshot({ path: outPath('voice-speaking.png') });
    await b.evaluate(() => { window.embody.mirror = false; });

    step('B turns around (Q): A is now on B\'s right');
    await b.keyboard.down('KeyQ');
    try {
      await waitFor(() => b.evaluate(() => {
        const { camera, THREE } = window.embody.three;
        return camera.getWorldDirection(new THREE.Vector3()).z > 0.9;
      }), { timeout: 8000, interval: 20, what: 'B facing +z' });
    } finally {
      await b.keyboard.up('KeyQ');
    }
    const right = await waitFor(() => audio(b).then((s) => (s.output.right > 0.005 && s.output.right > 1.5 * s.output.left ? s.output : null)),
      { timeout: 10000, what: 'B\'s right channel louder than its left' });
    console.log(`B turned around, A on its right: output RMS left ${right.left.toFixed(4)}, right ${right.right.toFixed(4)}, ratio ${(right.right / right.left).toFixed(2)}`);

    step('B mutes A for itself: still received, no longer played');
    await b.click(`#voice-peers [data-peer="${A}"]`);
    const mutedB = await audio(b);
    assert.deepEqual(mutedB.muted, [Number(A)]);
    assert.match(await b.textContent(`#voice-peers [data-peer="${A}"]`), /^Unmute Alice$/);
    await waitFor(() => audio(b).then((s) => s.received[A] > mutedB.received[A] + 25 && s.level[A] === 0 && s.output.left < 0.002 && s.output.right < 0.002),
      { timeout: 10000, what: 'A silent on B while muted' });
    assert.equal((await audio(b)).played[A], mutedB.played[A], 'nothing of A played while muted');
    await b.click(`#voice-peers [data-peer="${A}"]`);
    await waitFor(() => audio(b).then((s) => s.played[A] > mutedB.played[A] + 10), { what: 'A heard again after the unmute' });

    step('A mutes its microphone: nobody hears A');
    await a.click('#mic');
    assert.equal(await a.textContent('#mic'), 'Mic: off');
    // Stopped: the counts stay put over half a second (the last packets may still be in flight).
    const quiet = async (page, read) => {
      let last = null;
      await waitFor(async () => {
        const v = read(await audio(page));
        if (last && v === last.v && Date.now() - last.t >= 500) return true;
        if (!last || v !== last.v) last = { v, t: Date.now() };
        return false;
      }, { timeout: 5000, interval: 100, what: 'a count that stops growing' });
      return last.v;
    };
    const sentAfter = await quiet(a, (s) => s.sent);
    const receivedAfter = await quiet(b, (s) => s.received[A]);
    await waitFor(() => audio(b).then((s) => s.level[A] === 0 && s.output.left < 0.002 && s.output.right < 0.002 && s.mouth[A].open < 0.05),
      { what: 'A silent on B' });
    await sleep(300);
    const after = [await audio(a), await audio(b)];
    assert.equal(after[0].sent, sentAfter, 'A sends nothing muted');
    assert.equal(after[1].received[A], receivedAfter, 'B receives nothing from A muted');
    console.log(`A muted: sent stays ${sentAfter}, B received stays ${receivedAfter}, B output ${after[1].output.left.toFixed(5)}/${after[1].output.right.toFixed(5)}`);

    step('a page without WebCodecs joins, sees the others, and says voice is off');
    const c = await browser.newPage();
    await c.addInitScript(() => { delete window.AudioEncoder; delete window.AudioDecoder; });
    await c.goto(`${server.url}/?room=${room}&name=Cy&avatar=embody_compact_zup&mirror=0`);
    await waitConnected(c);
    await waitAvatars(c, 3, 30000);
    const sc = await audio(c);
    assert.equal(sc.enabled, false);
    assert.deepEqual(sc.supported, { capture: false, playback: false });
    assert.match(sc.note, /^Voice: this browser has no WebCodecs audio decoder\.$/);
    assert.equal(await c.isDisabled('#mic'), true);
    step('done');
  } catch (e) {
    for (const [n, p] of Object.entries(pages)) {
      const s = await audio(p).catch((err) => err.message);
      const fps = await p.evaluate(() => window.embody.frameRate).catch(() => null);
      console.log(`${n} (${fps} frames/s): ${JSON.stringify({ ...s, latency: s.latency?.length })}`);
    }
    throw e;
  } finally {
    await browser.close();
    await server.stop();
    rmSync(dir, { recursive: true, force: true });
  }
});
