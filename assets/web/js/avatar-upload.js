// Bringing your own avatar: the upload (POST /api/avatars, README "Bringing your own avatar
// (upload)") and the server's report put into words. No DOM and no three.js here, so that node can
// test it alone.

// The server tells a .glb from a .gltf by its first bytes anyway; the type is what it admits.
const TYPES = { glb: 'model/gltf-binary', vrm: 'model/gltf-binary', gltf: 'model/gltf+json' };

export const ACCEPT = '.glb,.vrm,.gltf';

export function contentTypeFor(fileName) {
  const ext = /\.([^.]+)$/.exec(fileName)?.[1]?.toLowerCase();
  return TYPES[ext] ?? 'application/octet-stream';
}

// The display name: the file's name without its extension (the server trims it to 64 bytes).
export function displayNameFor(fileName) {
  const base = fileName.replace(/^.*[\\/]/, '');
  return base.replace(/\.[^.]*$/, '') || base;
}

// -> {ok: true, status, entry, ms} or {ok: false, status, code, message, ms}. Never throws: a
// network failure or an answer that is not the server's JSON is a refusal with a code of our own.
export async function uploadAvatar(file, { token, fetch: fetchFn = globalThis.fetch, base = '' } = {}) {
  const t0 = performance.now();
  const url = `${base}/api/avatars?name=${encodeURIComponent(displayNameFor(file.name))}`;
  const headers = { 'Content-Type': contentTypeFor(file.name) };
  if (token) headers.Authorization = `Bearer ${token}`;
  let r;
  try {
    r = await fetchFn(url, { method: 'POST', headers, body: file });
  } catch (e) {
    return { ok: false, status: 0, code: 'network', message: `the upload did not reach the server (${e.message})`, ms: performance.now() - t0 };
  }
  let body = null;
  try { body = await r.json(); } catch { /* not JSON: an old server or a proxy's page */ }
  const ms = performance.now() - t0;
  if (r.ok && body && body.id) return { ok: true, status: r.status, entry: body, ms };
  if (body && body.code) return { ok: false, status: r.status, code: body.code, message: body.message ?? body.code, ms };
  return { ok: false, status: r.status, code: `http_${r.status}`, message: `the server answered ${r.status} ${r.statusText ?? ''}`.trim(), ms };
}

// The slots of the classifier (common/avatar/humanoid.cpp) in the groups a person thinks in.
export const SLOT_GROUPS = [
  ['torso', ['hips', 'spine', 'chest', 'neck', 'head']],
  ['arms', ['leftShoulder', 'leftUpperArm', 'leftLowerArm', 'leftHand', 'rightShoulder', 'rightUpperArm', 'rightLowerArm', 'rightHand']],
  ['hands/fingers', ['leftThumb', 'leftIndex', 'leftMiddle', 'leftRing', 'leftLittle', 'rightThumb', 'rightIndex', 'rightMiddle', 'rightRing', 'rightLittle']],
  ['legs', ['leftUpperLeg', 'leftLowerLeg', 'rightUpperLeg', 'rightLowerLeg']],
  ['feet/toes', ['leftFoot', 'leftToes', 'rightFoot', 'rightToes']],
];

// Which side of the body a slot is on, for the markers' colours: left, right or centre (the
// torso and the head, the face's jaw and eyes with it should a server ever send them: a pair of
// eyes sits on the centre line as far as arms and legs are concerned).
export function slotSide(slot) {
  if (/^(jaw|eyes?|(left|right)Eye)$/.test(slot)) return 'centre';
  if (/^left/.test(slot)) return 'left';
  if (/^right/.test(slot)) return 'right';
  return 'centre';
}

// entry: the upload's answer (catalog entry + report). -> {found, total, groups: [{group, found,
// total}], summary, notFound: [..], warnings: [..], pose, facing}.
export function describeReport(entry) {
  const bones = entry.bones ?? {};
  const report = entry.report ?? {};
  const groups = SLOT_GROUPS.map(([group, slots]) => ({ group, found: slots.filter((s) => s in bones).length, total: slots.length }));
  const found = groups.reduce((n, g) => n + g.found, 0);
  const total = groups.reduce((n, g) => n + g.total, 0);
  const summary = `${found} of ${total} body slots found: ` + groups.map((g) => `${g.group} ${g.found}/${g.total}`).join(', ');
  return {
    found, total, groups, summary,
    notFound: [...(report.not_found ?? [])],
    warnings: [...(report.warnings ?? [])],
    pose: report.pose ?? null,
    facing: report.facing_confidence ?? null,
  };
}
