// ctest entry point for one browser test file: checks what the tests need and exits 77 (reported
// as skipped through SKIP_RETURN_CODE) with the reason when something is missing; otherwise runs
// the file with node's test runner and returns its status.
//   node tests/browser/run.mjs vr.test.mjs
import { existsSync, accessSync, constants } from 'node:fs';
import { spawnSync } from 'node:child_process';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const repo = path.resolve(here, '../..');
const SKIP = 77;
const skip = (why) => {
  console.log(`SKIPPED: ${why}`);
  process.exit(SKIP);
};

const file = process.argv[2];
if (!file) {
  console.error('usage: node run.mjs <file.test.mjs>');
  process.exit(2);
}
const major = Number(process.versions.node.split('.')[0]);
if (major < 18) skip(`node ${process.versions.node} has no test runner (needs 18+)`);
if (!existsSync(path.join(repo, 'node_modules/playwright-core/package.json')))
  skip('node_modules/playwright-core is missing: run scripts/setup (npm install) first');
if (!existsSync(path.join(repo, 'node_modules/three/build/three.module.js')))
  skip('node_modules/three is missing: run scripts/setup (npm install) first');
if (!existsSync(path.join(repo, 'node_modules/iwer/build/iwer.min.js')))
  skip('node_modules/iwer is missing: run scripts/setup (npm install) first');
const chromium = process.env.EMBODY_CHROMIUM || '/usr/bin/chromium';
try {
  accessSync(chromium, constants.X_OK);
} catch {
  skip(`no Chromium at ${chromium} (apt-get install chromium, or set EMBODY_CHROMIUM)`);
}
const server = process.env.EMBODY_SERVER_BIN;
if (!server || !existsSync(server)) {
  console.error(`embody-server not found at ${server} (EMBODY_SERVER_BIN): build the embody-server target first`);
  process.exit(1);
}
// Files a test needs beyond the browser: the upload test uploads avatars of the shared corpus
// (EMBODY_CORPUS, else ../shared/corpus beside the repository; README "Tests").
const corpus = process.env.EMBODY_CORPUS || path.resolve(repo, '../shared/corpus');
const needs = {
  'upload.test.mjs': ['avatars/kaykit_knight.glb', 'avatars/khr_fox_negative_bevy.glb'],
};
for (const f of needs[file] ?? []) {
  if (!existsSync(path.join(corpus, f))) skip(`${path.join(corpus, f)} is missing (the shared corpus; set EMBODY_CORPUS)`);
}
const r = spawnSync(process.execPath, ['--test', '--test-reporter=spec', path.join(here, file)], { stdio: 'inherit', env: process.env });
process.exit(r.status ?? 1);
