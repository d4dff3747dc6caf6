// Embody web client: wires the connection, the room's avatars, input (VR or desktop), voice, the
// HUD and window.embody (the room state for tests and people debugging) together.
import * as THREE from 'three';
import { Connection, describeError } from './connection.js';
import { AvatarLibrary } from './avatars.js';
import { SnapshotClock, EntryBuffer } from './interpolation.js';
import { XRInput, placePose } from './xr-input.js';
import { DesktopControls } from './desktop.js';
import { JoinScreen } from './join-screen.js';
import { makeNameplate, placeNameplate } from './nameplates.js';
import { StatusLine } from './status.js';
import { curlsFromButtons } from './hand-curls.js';
import { CalibrationStep } from './calibration.js';
import { CalibrationOverlay } from './calibration-overlay.js';
import { createWorld, spawnPoint, simplifyMaterials } from './scene.js';
import { Voice } from './voice.js';
import { Mouth } from './mouth.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const INTERPOLATION_DELAY_TICKS = 2.5;

const status = new StatusLine($('status'), $('banner'));
const world = createWorld($('view'));
const { renderer, scene, camera, rig, mirror, mirrorGroup } = world;
const xr = new XRInput(renderer, world.low);
const desktop = new DesktopControls($('view'));
const clock = new SnapshotClock();
const calibration = new CalibrationStep();
const calibrationOverlay = new CalibrationOverlay(camera);

// Room state.
const room = {
  id: null,            // own user id (welcome.id)
  name: null,
  tickRate: 72,
  peers: new Map(),    // id -> {id, name, avatar}, the others
  users: new Map(),    // id -> user record (own included): {id, name, avatar, instance, buffer, ...}
  latencyMs: null,
  mirror: params.get('mirror') !== '0',
  spawned: false,
};
let connection = null;
let library = null;
let joinScreen = null;
let me = null;  // {name, room, avatar}
let calibrationSent = null;  // the last calibrate sent, {height, arm_span}
const voice = new Voice({ button: $('mic'), note: $('voice-note'), list: $('voice-peers'), peers: () => room.peers });

// ---- users and their avatars ----

function userRecord(id) {
  let u = room.users.get(id);
  if (!u) {
    const peer = room.peers.get(id);
    u = {
      id,
      self: id === room.id,
      name: id === room.id ? me.name : peer?.name ?? `user ${id}`,
      avatar: id === room.id ? me.avatar : peer?.avatar ?? '',
      instance: null,
      loadingAvatar: null,
      buffer: new EntryBuffer(),
      latest: null,
      latestTick: null,
      plate: null,
      hands: { left: null, right: null },
    };
    room.users.set(id, u);
  }
  ensureInstance(u);
  return u;
}

function ensureInstance(u) {
  // A peer in an avatar uploaded after this page loaded: the catalog is asked again (once for that
  // id), and its model loads then; until then nothing is drawn rather than the wrong body (the
  // snapshots carry the new avatar's bone layout). Not in the new catalog either: the default.
  if (u.avatar && library.lookup(u.avatar, () => { if (room.users.get(u.id) === u) ensureInstance(u); }) === 'pending') return;
  const want = library.info(u.avatar)?.id;
  if (!want || u.instance?.id === want || u.loadingAvatar === want) return;
  u.loadingAvatar = want;
  library.instantiate(want).then((inst) => {
    if (room.users.get(u.id) !== u || u.loadingAvatar !== want) return;
    u.loadingAvatar = null;
    u.instance?.dispose();
    u.instance = inst;
    inst.root.visible = false;  // until its first entry
    if (world.low) simplifyMaterials(inst.root);
    inst.hideHead(u.self);
    u.mouth = u.self ? null : new Mouth(inst);  // moved by the voice heard from that user
    scene.add(inst.root);
    if (!u.self && !u.plate) {
      u.plate = makeNameplate(u.name);
      scene.add(u.plate);
    }
  }).catch((e) => {
    u.loadingAvatar = null;
    status.message(`Could not load avatar ${want}: ${e.message}`);
  });
}

function removeUser(id) {
  const u = room.users.get(id);
  if (!u) return;
  u.instance?.dispose();
  u.plate?.removeFromParent();
  room.users.delete(id);
  voice.removePeer(id);
}

function clearRoom() {
  for (const id of [...room.users.keys()]) removeUser(id);
  room.peers.clear();
}

// ---- connection ----

function wsUrl() {
  const override = params.get('ws');
  if (override) return override;
  return `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
}

function join({ name, room: roomName, avatar }) {
  me = { name, room: roomName, avatar: library.info(avatar)?.id ?? library.defaultId };
  try { localStorage.setItem('embody.join', JSON.stringify(me)); } catch { /* private mode */ }
  const q = new URLSearchParams(location.search);
  q.set('room', me.room);
  q.set('name', me.name);
  q.set('avatar', me.avatar);
  history.replaceState(null, '', `${location.pathname}?${q}`);
  joinScreen?.hide();
  $('hud').hidden = false;
  $('hud-avatar').value = me.avatar;
  const height = Number(params.get('height')) || undefined;
  connection = new Connection({ url: wsUrl(), name: me.name, room: me.room, avatar: me.avatar, token: params.get('token') || undefined, height, voice: voice.wanted });
  connection.addEventListener('state', (ev) => onState(ev.detail));
  connection.addEventListener('welcome', (ev) => onWelcome(ev.detail));
  connection.addEventListener('snapshot', (ev) => onSnapshot(ev.detail.snapshot, ev.detail.received));
  connection.addEventListener('peer_joined', (ev) => {
    const p = ev.detail.peer;
    room.peers.set(p.id, p);
    status.message(`${p.name} joined`);
  });
  connection.addEventListener('peer_left', (ev) => {
    const p = room.peers.get(ev.detail.id);
    room.peers.delete(ev.detail.id);
    removeUser(ev.detail.id);
    if (p) status.message(`${p.name} left`);
  });
  connection.addEventListener('peer_avatar', (ev) => {
    const { id, avatar } = ev.detail;
    const p = room.peers.get(id);
    if (p) p.avatar = avatar;
    if (id === room.id) me.avatar = avatar;
    const u = room.users.get(id);
    if (u) {
      u.avatar = avatar;
      u.buffer = new EntryBuffer();  // a new body: do not blend across bone layouts
      ensureInstance(u);
    }
  });
  connection.addEventListener('server-error', (ev) => {
    const e = ev.detail;
    if (e.code.startsWith('voice_')) voice.serverError(e);
    else if (e.code === 'pose_rate' || e.code === 'pose_invalid') console.warn('embody:', e.code, e.message);
    else status.message(describeError(e.code, e.message), e.fatal);
  });
  connection.addEventListener('disconnected', (ev) => {
    if (ev.detail.wasConnected) status.message(`Connection lost (${ev.detail.code}); reconnecting...`, true);
  });
  // A calibration from before a Leave is still this user's.
  if (calibrationSent) connection.calibrate(calibrationSent.height, calibrationSent.arm_span);
  connection.start();
}

function onState({ state, attempt, retryInMs, code, message, final }) {
  if (state === 'connecting') {
    status.set('connecting', attempt ? `reconnecting (attempt ${attempt}${retryInMs ? `, in ${(retryInMs / 1000).toFixed(1)} s` : ''})...` : 'connecting...');
  } else if (state === 'connected') {
    status.message('');
    updateStatus();
  } else if (state === 'error') {
    const text = describeError(code, message);
    status.set('error', `error: ${text}`);
    status.message(text, true);
    if (final && !room.id) {
      // Refused before joining: back to the join screen with the reason.
      $('hud').hidden = true;
      joinScreen?.show(text);
    }
  }
}

function onWelcome(w) {
  const sameRoom = room.name === w.room;
  clearRoom();
  room.id = w.id;
  room.name = w.room;
  room.tickRate = w.tick_rate || 72;
  room.latencyMs = null;
  clock.reset(room.tickRate);
  for (const p of w.peers) room.peers.set(p.id, p);
  userRecord(room.id);
  voice.attach(connection);
  if (!room.spawned || !sameRoom) {
    const s = spawnPoint(w.peers.length);
    desktop.place(s.x, s.z, s.yaw);
    room.spawned = true;
  }
  updateStatus();
}

// Send times of our pose frames by seq, for the latency from ack_seq.
const sentAt = new Float64Array(65536);
let lastAck = -1;

function onSnapshot(snap, received) {
  clock.observe(snap.tick, received);
  voice.receive(snap.voice);
  for (const e of snap.entries) {
    if (!room.users.has(e.id) && !room.peers.has(e.id) && e.id !== room.id) continue;  // not announced yet
    const u = userRecord(e.id);
    u.buffer.push(snap.tick, e);
    u.latest = e;
    u.latestTick = snap.tick;
    if (u.self && e.ack_seq !== lastAck && e.ack_seq !== 0) {
      lastAck = e.ack_seq;
      const t = sentAt[e.ack_seq];
      if (t > 0) {
        const ms = received - t;
        room.latencyMs = room.latencyMs === null ? ms : room.latencyMs * 0.8 + ms * 0.2;
      }
    }
  }
}

function updateStatus() {
  if (connection?.state !== 'connected') return;
  status.connected({
    room: room.name, users: room.peers.size + 1, latencyMs: room.latencyMs, tickRate: room.tickRate,
    mode: xr.presenting ? 'VR' : 'desktop',
  });
}
setInterval(updateStatus, 300);

// ---- input, sending at most tick_rate frames a second ----

let seq = 0;
let nextSendAt = 0;
const sendPose = { head: null, left: null, right: null, buttons: null, hands: null, seq: 0, client_time_ms: 0 };
const sendHands = { flags: 0, left: null, right: null };
const placed = { head: {}, left: {}, right: {} };

function sendInput(now, pose, placement) {
  if (!connection || connection.state !== 'connected') return;
  // At most tick_rate frames a second on average: a 90 Hz headset sends 72 of its 90 frames to a
  // 72 Hz server (a schedule, not a minimum gap, which would halve it to 45).
  const interval = 1000 / room.tickRate;
  if (now < nextSendAt) return;
  nextSendAt = Math.max(nextSendAt + interval, now - interval / 2);
  for (const k of ['head', 'left', 'right']) {
    if (!pose.valid[k]) sendPose[k] = null;
    else sendPose[k] = placement ? placePose(placement, pose[k], placed[k]) : pose[k];
  }
  sendPose.buttons = pose.buttons;
  sendPose.hands = connection.handsAccepted ? handsBlock(pose) : null;
  seq = (seq + 1) & 0xffff;
  if (seq === 0) seq = 1;
  sendPose.seq = seq;
  sendPose.client_time_ms = Math.floor(now) >>> 0;
  if (connection.sendPose(sendPose)) {
    sentAt[seq] = now;
  }
}

// The hands block: curls of the hand-tracked hands; a controller's hand gets them from its
// buttons, as the server would derive them (its tracked bit stays clear).
function handsBlock(pose) {
  const b = pose.buttons;
  const t = pose.tracked ?? {};
  sendHands.flags = (t.left ? 1 : 0) | (t.right ? 2 : 0);
  sendHands.left = (t.left && pose.hands.left) || curlsFromButtons(b.left_grip, b.left_trigger);
  sendHands.right = (t.right && pose.hands.right) || curlsFromButtons(b.right_grip, b.right_trigger);
  return sendHands;
}

// ---- render loop ----

// The own head is hidden in first person but shown in the mirror: the mirror is drawn first
// (renderOrder -1) and renders the scene itself, with the head, just before its own draw.
const mirrorBeforeRender = mirror.onBeforeRender;
mirror.onBeforeRender = function (...args) {
  const inst = room.users.get(room.id)?.instance;
  if (inst) {
    inst.setHeadScale(1);
    inst.refreshSkin();
  }
  mirrorBeforeRender.apply(this, args);
  if (inst) {
    inst.hideHead(true);
    inst.refreshSkin();
  }
};

let lastFrame = performance.now();
const _v = new THREE.Vector3();
const frameTimes = [];  // the last second's frame times, for embody.frameRate

function frame(time, xrFrame) {
  const now = performance.now();
  frameTimes.push(now);
  while (frameTimes[0] < now - 1000) frameTimes.shift();
  const dt = Math.min(0.1, (now - lastFrame) / 1000);
  lastFrame = now;

  if (xr.presenting) {
    const pose = xr.read(xrFrame);
    rig.updateMatrixWorld(true);
    if (pose) sendInput(now, pose, rig.matrixWorld);
    voice.pushToTalk('xr', !!pose?.talk);
    updateCalibration(now, pose);
  } else if (room.id !== null) {
    const pose = desktop.update(dt, camera);
    camera.position.fromArray(pose.head.position);
    camera.quaternion.fromArray(pose.head.rotation);
    sendInput(now, pose, null);
  }

  const t = clock.renderTick(now, INTERPOLATION_DELAY_TICKS);
  for (const u of room.users.values()) {
    if (!u.instance) continue;
    const e = u.buffer.sample(t);
    if (!e) continue;
    u.instance.apply(e);
    u.instance.root.visible = true;
    u.hands.left = u.instance.worldOf('leftHand', _v)?.toArray() ?? null;
    u.hands.right = u.instance.worldOf('rightHand', _v)?.toArray() ?? null;
    u.mouth?.update(voice.levelOf(u.id), dt);
    if (u.plate) {
      placeNameplate(u.plate, u.instance);
      u.plate.userData.setVoice(voice.speaking(u.id), voice.muted.has(u.id));
    }
  }
  voice.update(camera, room.users);
  mirrorGroup.visible = room.mirror;
  renderer.render(scene, camera);
}
renderer.setAnimationLoop(frame);

// ---- the calibration step (VR only): a T once, then calibrate {height, arm_span} ----

function startCalibration() {
  calibration.start(performance.now() / 1000);
}

function updateCalibration(nowMs, pose) {
  const now = nowMs / 1000;
  const v = pose?.valid;
  const found = calibration.update(now, v?.head ? pose.head.position : null,
    v?.left ? pose.left.position : null, v?.right ? pose.right.position : null);
  if (found && connection) {
    connection.calibrate(found.height, found.arm_span);
    calibrationSent = found;
  }
  if (calibration.active) {
    const holding = calibration.phase === 'holding';
    calibrationOverlay.show(holding ? 'Hold still...' : 'Stand straight, arms out in a T',
      `to fit your avatar to you · skips in ${Math.ceil(calibration.secondsLeft(now))} s`,
      holding ? calibration.progress(now) : null);
  } else if (calibration.showing(now)) {
    const r = calibration.result;
    calibrationOverlay.show('Calibrated', `height ${r.height.toFixed(2)} m · arm span ${r.arm_span.toFixed(2)} m`);
  } else {
    calibrationOverlay.hide();
  }
}

$('recalibrate').addEventListener('click', () => {
  if (xr.presenting) startCalibration();
});

// ---- HUD ----

function setMirror(on) {
  room.mirror = !!on;
  $('mirror-toggle').textContent = `Mirror: ${room.mirror ? 'on' : 'off'}`;
  $('mirror-toggle').setAttribute('aria-pressed', String(room.mirror));
}
$('mirror-toggle').addEventListener('click', () => setMirror(!room.mirror));
addEventListener('keydown', (e) => {
  if (e.code === 'KeyM' && !(e.target instanceof HTMLInputElement)) setMirror(!room.mirror);
});
setMirror(room.mirror);

$('enter-vr').addEventListener('click', async () => {
  try {
    if (xr.presenting) {
      await xr.exit();
      return;
    }
    // The tracking space starts where the desktop body stands, turned the same way.
    rig.position.set(desktop.position.x, 0, desktop.position.z);
    rig.rotation.set(0, desktop.yaw, 0);
    camera.position.set(0, 1.6, 0);
    camera.quaternion.identity();
    await xr.enter();
  } catch (e) {
    status.message(`Could not enter VR: ${e.message}`);
  }
});
xr.addEventListener('start', () => {
  $('enter-vr').textContent = 'Exit VR';
  $('recalibrate').hidden = false;
  startCalibration();
  updateStatus();
});
xr.addEventListener('end', () => {
  $('enter-vr').textContent = 'Enter VR';
  $('recalibrate').hidden = true;
  calibration.stop();
  calibrationOverlay.hide();
  voice.pushToTalk('xr', false);
  rig.position.set(0, 0, 0);
  rig.rotation.set(0, 0, 0);
  world.resize();
  updateStatus();
});

$('leave').addEventListener('click', () => {
  connection?.stop();
  connection = null;
  voice.detach();
  clearRoom();
  room.id = null;
  room.name = null;
  room.spawned = false;
  $('hud').hidden = true;
  status.set('connecting', 'not connected');
  joinScreen.show();
});

// ---- window.embody: the room state for tests and debugging ----

function bonesBySlot(u) {
  const e = u.latest;
  const order = library.info(u.avatar)?.bone_order ?? [];
  if (!e) return null;
  const out = {};
  order.forEach((slot, i) => { if (e.bones[i]) out[slot] = e.bones[i]; });
  return out;
}

window.embody = {
  get status() { return document.body.dataset.embodyStatus; },
  get id() { return room.id; },
  get room() { return room.name; },
  get tickRate() { return room.tickRate; },
  get latencyMs() { return room.latencyMs; },
  get mode() { return xr.presenting ? 'vr' : 'desktop'; },
  get frameRate() { return frameTimes.length; },  // frames in the last second (XR frames in VR)
  get xrSupported() { return xr.supported; },
  get mirror() { return room.mirror; },
  set mirror(on) { setMirror(on); },
  get lastError() { return connection?.lastError ?? null; },
  // The VR calibration step: its phase (off | waiting | holding | done | skipped), the calibrate
  // sent ({height, arm_span} or null) and whether its prompt shows.
  get calibration() {
    return { phase: calibration.phase, sent: calibrationSent && { ...calibrationSent }, overlay: calibrationOverlay.visible };
  },
  get peers() { return [...room.peers.values()].map((p) => ({ ...p })); },
  // Voice: the microphone (as its button), muting a peer for this listener only, and
  // audio = {sent, received: {id: frames}, played, late, level: {id: 0..1 decoded RMS now},
  // speaking, muted, output: {left, right} (smoothed RMS of what this page plays), latency: [ms
  // from capture on the speaker to heard here, per packet played], mouth: {id: {kind, open}}, ...}.
  get microphone() { return voice.microphone; },
  set microphone(on) { voice.setMicrophone(on); },
  mutePeer(id, on = true) { voice.mute(id, on); },
  get audio() {
    const mouth = {};
    for (const u of room.users.values()) if (u.mouth) mouth[u.id] = { kind: u.mouth.kind, open: u.mouth.open };
    return { ...voice.stats(), mouth };
  },
  // The join screen's upload: {status: idle | uploading | ready | refused, id, code, message,
  // httpStatus, file, bytes, uploadMs, previewMs, markers: {left, right, centre}, summary}.
  get upload() {
    const u = joinScreen?.upload;
    return u ? { ...u, markers: u.markers && { ...u.markers } } : { status: 'idle' };
  },
  // Whether the join screen's preview turns (tests hold it still for a screenshot).
  get previewTurning() { return joinScreen?.turning ?? true; },
  set previewTurning(on) { if (joinScreen) joinScreen.turning = !!on; },
  // Avatar ids this page asked the server's catalog about again (each once), and the catalog's ids.
  get catalogLookups() { return library ? [...library.lookups.keys()] : []; },
  get catalog() { return library ? [...library.catalog.keys()] : []; },
  get avatars() {
    const out = {};
    for (const u of room.users.values()) {
      out[u.id] = {
        id: u.id, name: u.name, avatar: u.avatar, self: u.self, loaded: !!u.instance,
        model: u.instance?.id ?? null,  // the avatar whose model is drawn (the default for an unknown id)
        visible: !!u.instance?.root.visible, tick: u.latestTick, ack_seq: u.latest?.ack_seq ?? null,
        flags: u.latest?.flags ?? null, root_position: u.latest?.root_position ?? null,
        scale: u.latest?.scale ?? null, bones: bonesBySlot(u),
        hands: { left: u.hands.left, right: u.hands.right },
        fingers: u.instance?.fingerTips() ?? null, curls: u.latest?.hands ?? null,
        headHidden: !!u.instance?.headHidden,
      };
    }
    return out;
  },
  // Everything above as one plain object (page.evaluate returns it whole).
  state() {
    const { status: s, id, room: r, tickRate, latencyMs, mode, frameRate, xrSupported, mirror: m, lastError, calibration: c, peers, avatars,
      upload, catalogLookups, catalog: cat } = this;
    return { status: s, id, room: r, tickRate, latencyMs, mode, frameRate, xrSupported, mirror: m, lastError, calibration: c, peers, avatars,
      upload, catalogLookups, catalog: cat };
  },
  // World point -> CSS pixels in the current view (null when behind the camera).
  project(p) {
    const cam = xr.presenting ? renderer.xr.getCamera() : camera;
    const v = new THREE.Vector3(p[0], p[1], p[2]).project(cam.isArrayCamera && cam.cameras.length ? cam.cameras[0] : cam);
    if (v.z > 1) return null;
    return [(v.x + 1) / 2 * innerWidth, (1 - v.y) / 2 * innerHeight];
  },
  // For tests: the three.js scene objects.
  three: { scene, camera, renderer, rig, THREE },
};

// ---- start ----

async function fetchCatalog() {
  const r = await fetch('/api/avatars');
  if (!r.ok) throw new Error(`HTTP ${r.status}`);
  return r.json();
}

// One entry, for an avatar this page does not know yet; null when the server has none of that id.
async function fetchEntry(id) {
  const r = await fetch(`/api/avatars/${encodeURIComponent(id)}`);
  if (r.status === 404) return null;
  if (!r.ok) throw new Error(`HTTP ${r.status}`);
  return r.json();
}

async function main() {
  let catalog;
  try {
    catalog = await fetchCatalog();
  } catch (e) {
    status.set('error', `error: cannot load the avatar catalog (${e.message})`);
    return;
  }
  library = new AvatarLibrary(catalog, { fetchEntry });
  const sel = $('hud-avatar');
  const addOption = (info) => {
    const o = document.createElement('option');
    o.value = info.id;
    o.textContent = info.uploaded ? `${info.name || info.id} (uploaded)` : info.name || info.id;
    sel.append(o);
  };
  for (const info of catalog) addOption(info);
  library.addEventListener('added', (ev) => addOption(ev.detail));
  sel.addEventListener('change', () => connection?.setAvatar(sel.value));
  xr.probe().then((ok) => { $('enter-vr').hidden = !ok; });
  $('help').hidden = false;

  let saved = {};
  try { saved = JSON.parse(localStorage.getItem('embody.join') ?? '{}'); } catch { /* none */ }
  const defaults = {
    name: params.get('name') ?? saved.name ?? '',
    room: params.get('room') ?? saved.room ?? 'lobby',
    avatar: params.get('avatar') ?? saved.avatar ?? pickAvatar(catalog, params.get('name') ?? ''),
  };
  joinScreen = new JoinScreen({ form: $('join'), library, defaults, onJoin: join, token: params.get('token') || null });
  if (params.get('room') && params.get('name')) {
    const avatar = params.get('avatar');
    if (avatar && !library.catalog.has(avatar)) status.message(`Unknown avatar "${avatar}": using ${library.defaultId}.`);
    join({ name: params.get('name'), room: params.get('room'), avatar: defaults.avatar });
  } else {
    status.set('connecting', 'not connected');
    joinScreen.show();
  }
}

// Without a choice, people get different avatars (stable per name), bundled characters: the
// catalog lists everybody's uploads too, which are theirs to wear, and the test mannequins.
function pickAvatar(catalog, name) {
  let h = 0;
  for (const c of name) h = (h * 31 + c.codePointAt(0)) >>> 0;
  const characters = catalog.filter((a) => !a.uploaded && !a.mannequin);
  const bundled = catalog.filter((a) => !a.uploaded);
  const from = characters.length ? characters : bundled.length ? bundled : catalog;
  return from[h % from.length]?.id;
}

main();
