// Shared pieces of the browser tests: a real embody-server process, Debian's Chromium driven by
// playwright-core, IWER (a Meta Quest 3 emulation) injected into a page, screenshots and polling.
import { spawn } from 'node:child_process';
import { mkdtempSync, readFileSync, existsSync, mkdirSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { setTimeout as sleep } from 'node:timers/promises';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { decodePng, colourCounts } from './png.mjs';

export const REPO = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const SERVER_BIN = process.env.EMBODY_SERVER_BIN || path.join(REPO, 'build/bin/embody-server');
export const CHROMIUM = process.env.EMBODY_CHROMIUM || '/usr/bin/chromium';
export const OUT_DIR = process.env.EMBODY_BROWSER_OUT || path.join(path.dirname(path.dirname(SERVER_BIN)), 'browser');
export { sleep };

// Starts embody-server on `port` (0: an ephemeral one). Resolves when it listens.
export async function startServer({ port = 0, args = [] } = {}) {
  if (!existsSync(SERVER_BIN)) throw new Error(`no server binary at ${SERVER_BIN} (set EMBODY_SERVER_BIN)`);
  const dir = mkdtempSync(path.join(tmpdir(), 'embody-browser-'));
  const portFile = path.join(dir, 'port');
  // What the server keeps (uploads) goes to this server's own folder unless the test names one.
  const data = args.includes('--data') ? [] : ['--data', path.join(dir, 'data')];
  const proc = spawn(SERVER_BIN, ['--assets', path.join(REPO, 'assets'), '--port', String(port), '--port-file', portFile, ...data, ...args],
    { cwd: REPO, stdio: ['ignore', 'pipe', 'pipe'] });
  let log = '';
  const keep = (d) => { log = (log + d).slice(-20000); };
  proc.stdout.on('data', keep);
  proc.stderr.on('data', keep);
  let exited = null;
  proc.on('exit', (code, signal) => { exited = { code, signal }; });
  const deadline = Date.now() + 15000;
  let actual = 0;
  while (Date.now() < deadline) {
    if (exited) throw new Error(`embody-server exited (${JSON.stringify(exited)}):\n${log}`);
    if (existsSync(portFile)) {
      const text = readFileSync(portFile, 'utf8').trim();
      if (/^\d+$/.test(text) && Number(text) > 0) {
        actual = Number(text);
        try {
          const r = await fetch(`http://127.0.0.1:${actual}/healthz`);
          if (r.ok) break;
        } catch { /* not yet */ }
      }
    }
    await sleep(50);
  }
  if (!actual) throw new Error(`embody-server did not start:\n${log}`);
  return {
    port: actual,
    url: `http://127.0.0.1:${actual}`,
    proc,
    log: () => log,
    async stop() {
      if (exited) return;
      const done = new Promise((r) => proc.once('exit', r));
      proc.kill('SIGTERM');
      const t = setTimeout(() => proc.kill('SIGKILL'), 5000);
      await done;
      clearTimeout(t);
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

// Debian's Chromium, headless, WebGL through SwiftShader, a fresh profile. args: more command-line
// switches for this browser (the voice test's fake microphone), after the common ones.
export async function launchBrowser({ args = [] } = {}) {
  // launch() starts Chromium with a fresh temporary profile (its --user-data-dir) every time.
  const browser = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      // Several pages render at once: keep timers and frames of the unfocused ones running.
      '--disable-background-timer-throttling', '--disable-renderer-backgrounding',
      '--disable-backgrounding-occluded-windows',
      ...args,
    ],
  });
  return {
    browser,
    // Each page in its own context (its own window: no background-tab throttling, own storage).
    // permissions: granted to the page's origin (e.g. ['microphone']).
    async newPage({ emulateQuest = false, viewport = { width: 960, height: 540 }, permissions = [] } = {}) {
      const context = await browser.newContext({ viewport, permissions });
      const page = await context.newPage();
      page.on('pageerror', (e) => console.error(`[page error] ${e.message}`));
      page.on('console', (m) => {
        // Refused connections while the server is down are expected (the reconnect test).
        if (m.type() === 'error' && !/ERR_CONNECTION_REFUSED/.test(m.text())) console.error(`[console] ${m.text()}`);
      });
      if (emulateQuest) await page.addInitScript({ content: iwerScript() });
      return page;
    },
    async close() {
      await browser.close();
    },
  };
}

// IWER's UMD build, then a Quest 3 installed over headless Chromium's own (inline-only) navigator.xr.
let iwerCache = null;
function iwerScript() {
  if (!iwerCache) {
    const lib = readFileSync(path.join(REPO, 'node_modules/iwer/build/iwer.min.js'), 'utf8');
    iwerCache = `${lib}
;(() => {
  const device = new IWER.XRDevice(IWER.metaQuest3);
  device.installRuntime({ forceInstall: true });
  window.__xrDevice = device;
})();`;
  }
  return iwerCache;
}

export async function waitFor(fn, { timeout = 10000, interval = 50, what = 'condition' } = {}) {
  const deadline = Date.now() + timeout;
  let last;
  while (Date.now() < deadline) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) {
      last = e;
    }
    await sleep(interval);
  }
  throw new Error(`timed out after ${timeout} ms waiting for ${what} (last: ${last instanceof Error ? last.message : JSON.stringify(last)})`);
}

export const state = (page) => page.evaluate(() => window.embody?.state?.() ?? null);
export const status = (page) => page.evaluate(() => document.body.dataset.embodyStatus);

export async function waitConnected(page, timeout = 15000) {
  await waitFor(() => status(page).then((s) => s === 'connected'), { timeout, what: 'embodyStatus connected' });
  return state(page);
}

// Waits until the page shows `count` avatars, each loaded and posed from a snapshot.
export async function waitAvatars(page, count, timeout = 15000) {
  return waitFor(async () => {
    const s = await state(page);
    const shown = Object.values(s?.avatars ?? {}).filter((a) => a.visible && a.hands.right);
    return shown.length >= count ? s : null;
  }, { timeout, what: `${count} avatars posed` });
}

// Two users in one room: A on an emulated Quest 3 (IWER) wearing embody_mixamo_t, B on a desktop
// page wearing embody_blender_a; both connected and each seeing both avatars. -> {a, b, sa, sb}
// (the pages and their first connected states).
export async function openQuestAndDesktop(browser, server, room) {
  const a = await browser.newPage({ emulateQuest: true });
  const b = await browser.newPage();
  await Promise.all([
    a.goto(`${server.url}/?room=${room}&name=Alice&avatar=embody_mixamo_t`),
    b.goto(`${server.url}/?room=${room}&name=Bob&avatar=embody_blender_a`),
  ]);
  const sa = await waitConnected(a);
  const sb = await waitConnected(b);
  await waitAvatars(a, 2);
  await waitAvatars(b, 2);
  return { a, b, sa, sb };
}

export function distance(a, b) {
  return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

export function outPath(name) {
  mkdirSync(OUT_DIR, { recursive: true });
  return path.join(OUT_DIR, name);
}

export function roomName(prefix) {
  return `${prefix}-${process.pid}-${Date.now() % 100000}`;
}

// Saves a screenshot of the page and checks that it is not blank and shows the body colour of
// each avatar in `ids` (the HUD's rectangles left out).
export async function assertShowsTwoAvatars(page, file, ids) {
  await page.screenshot({ path: file });
  const hud = await page.evaluate(() => [...document.querySelectorAll('#hud > *:not([hidden])')]
    .map((e) => e.getBoundingClientRect()).map((r) => ({ x: r.x, y: r.y, width: r.width, height: r.height })));
  const { counts, notBackground, total } = colourCounts(decodePng(readFileSync(file)), hud);
  const msg = `${file}: ${JSON.stringify(counts)}, ${notBackground}/${total} pixels not background`;
  assert.ok(notBackground > total * 0.1, `blank screenshot? ${msg}`);
  for (const id of ids) assert.ok(counts[id] > 100, `avatar ${id} not visible in ${msg}`);
  return { counts, notBackground };
}
