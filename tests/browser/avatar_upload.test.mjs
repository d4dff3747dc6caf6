// The upload module of the web client (assets/web/js/avatar-upload.js) in node: the request it
// makes, how it reads answers and refusals, and the report in words. No browser, no server.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { contentTypeFor, displayNameFor, uploadAvatar, describeReport, slotSide } from '../../assets/web/js/avatar-upload.js';

test('Content-Type from the extension, the name from the file name', () => {
  assert.equal(contentTypeFor('me.glb'), 'model/gltf-binary');
  assert.equal(contentTypeFor('Me.VRM'), 'model/gltf-binary');
  assert.equal(contentTypeFor('me.gltf'), 'model/gltf+json');
  assert.equal(contentTypeFor('me.fbx'), 'application/octet-stream');
  assert.equal(contentTypeFor('me'), 'application/octet-stream');
  assert.equal(displayNameFor('kaykit_knight.glb'), 'kaykit_knight');
  assert.equal(displayNameFor('my.avatar.v2.vrm'), 'my.avatar.v2');
  assert.equal(displayNameFor('C:\\fakepath\\me.glb'), 'me');
  assert.equal(displayNameFor('.glb'), '.glb');
});

function fakeFetch(status, body, seen) {
  return async (url, init) => {
    seen.push({ url, init });
    const text = typeof body === 'string' ? body : JSON.stringify(body);
    return { ok: status >= 200 && status < 300, status, statusText: 'X', json: async () => JSON.parse(text) };
  };
}

test('the request: POST, type, ?name=, the token as a bearer', async () => {
  const seen = [];
  const file = { name: 'Ana Ü.glb', size: 3 };
  const r = await uploadAvatar(file, { token: 'abc', fetch: fakeFetch(201, { id: 'f00', bones: {} }, seen) });
  assert.equal(r.ok, true);
  assert.equal(r.status, 201);
  assert.equal(r.entry.id, 'f00');
  assert.equal(seen[0].url, `/api/avatars?name=${encodeURIComponent('Ana Ü')}`);
  assert.equal(seen[0].init.method, 'POST');
  assert.equal(seen[0].init.body, file);
  assert.deepEqual(seen[0].init.headers, { 'Content-Type': 'model/gltf-binary', Authorization: 'Bearer abc' });
  const seen2 = [];
  await uploadAvatar(file, { fetch: fakeFetch(200, { id: 'f00' }, seen2) });
  assert.equal(seen2[0].init.headers.Authorization, undefined, 'no token, no header');
});

test('refusals: the server\'s code and message; other failures get codes of their own', async () => {
  const file = { name: 'fox.glb' };
  const r = await uploadAvatar(file, { fetch: fakeFetch(422, { code: 'not_humanoid', message: 'not a humanoid: four legs' }, []) });
  assert.deepEqual([r.ok, r.status, r.code, r.message], [false, 422, 'not_humanoid', 'not a humanoid: four legs']);
  const r2 = await uploadAvatar(file, { fetch: fakeFetch(502, '<html>', []) });
  assert.deepEqual([r2.ok, r2.code], [false, 'http_502']);
  const r3 = await uploadAvatar(file, { fetch: async () => { throw new Error('refused'); } });
  assert.deepEqual([r3.ok, r3.status, r3.code], [false, 0, 'network']);
  assert.match(r3.message, /refused/);
});

test('the report in words: found per group, not found, warnings', () => {
  const slots = ['hips', 'spine', 'chest', 'head', 'leftUpperArm', 'leftLowerArm', 'leftHand', 'rightUpperArm',
    'rightLowerArm', 'rightHand', 'leftUpperLeg', 'leftLowerLeg', 'leftFoot', 'leftToes', 'rightUpperLeg',
    'rightLowerLeg', 'rightFoot', 'rightToes', 'leftThumb'];
  const bones = Object.fromEntries(slots.map((s, i) => [s, { name: s, node: i }]));
  const d = describeReport({ bones, report: { not_found: ['neck: none'], warnings: ['w'], pose: 'T', facing_confidence: 1 } });
  assert.equal(d.found, 19);
  assert.equal(d.total, 31);
  assert.equal(d.summary, '19 of 31 body slots found: torso 4/5, arms 6/8, hands/fingers 1/10, legs 4/4, feet/toes 4/4');
  assert.deepEqual(d.notFound, ['neck: none']);
  assert.deepEqual(d.warnings, ['w']);
  assert.equal(d.pose, 'T');
  const empty = describeReport({});
  assert.equal(empty.found, 0);
  assert.deepEqual(empty.notFound, []);
});

test('sides of the slots, for the marker colours', () => {
  assert.equal(slotSide('leftHand'), 'left');
  assert.equal(slotSide('rightToes'), 'right');
  for (const s of ['hips', 'spine', 'chest', 'neck', 'head', 'jaw', 'eyes', 'leftEye', 'rightEye']) assert.equal(slotSide(s), 'centre');
});
