// WebXR: the "Enter VR" session and, on every XR frame, the headset and both controllers with
// grip/trigger, in the tracking space (local-floor). main.js places that space in the room and
// sends at most tick_rate frames a second.
//
// The solver's controller convention (common/ik/solver.hpp) is the wrist joint, -Z along the
// fingers of an open hand, +Y toward the thumb. WebXR's grip space is the centroid of the fist
// around the controller's handle, -Z along the handle (through the fist, toward the thumb), +X
// perpendicular to the palm. So: the thumb (+Y) is grip -Z, the open fingers (-Z) are grip -Y,
// which is the grip frame turned -90 degrees about its X axis, and the wrist sits a few
// centimetres behind the fist along the fingers.
//
// With hand tracking (the 'hand-tracking' feature, an input source with `hand`), the hand's 25
// joints give that side's pose (the wrist joint, turned to the same convention) and its finger
// curls (hand-curls.js); pose.tracked says which hands those are.
import * as THREE from 'three';
import { handCurls, wristPose } from './hand-curls.js';

const GRIP_TO_HAND = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(1, 0, 0), -Math.PI / 2);
const WRIST_BEHIND_FIST = 0.05;  // metres

export class XRInput extends EventTarget {
  constructor(renderer, lowQuality = false) {
    super();
    this.renderer = renderer;
    this.session = null;
    this.supported = false;
    renderer.xr.enabled = true;
    renderer.xr.setReferenceSpaceType('local-floor');
    if (lowQuality) renderer.xr.setFramebufferScaleFactor(0.5);
    this.pose = {
      head: { position: [0, 1.6, 0], rotation: [0, 0, 0, 1] },
      left: { position: [0, 0, 0], rotation: [0, 0, 0, 1] },
      right: { position: [0, 0, 0], rotation: [0, 0, 0, 1] },
      buttons: { left_grip: 0, left_trigger: 0, right_grip: 0, right_trigger: 0 },
      valid: { head: false, left: false, right: false },
      hands: { left: null, right: null },          // curls from hand tracking, null for a controller
      tracked: { left: false, right: false },
      talk: false,                                 // push-to-talk: A or X held (voice.js)
    };
  }

  async probe() {
    try {
      this.supported = !!(navigator.xr && (await navigator.xr.isSessionSupported('immersive-vr')));
    } catch {
      this.supported = false;
    }
    return this.supported;
  }

  get presenting() {
    return !!this.session;
  }

  async enter() {
    if (this.session) return this.session;
    const session = await navigator.xr.requestSession('immersive-vr', {
      requiredFeatures: ['local-floor'],
      optionalFeatures: ['bounded-floor', 'hand-tracking'],
    });
    session.addEventListener('end', () => {
      this.session = null;
      this.dispatchEvent(new Event('end'));
    });
    await this.renderer.xr.setSession(session);
    this.session = session;
    this.dispatchEvent(new Event('start'));
    return session;
  }

  async exit() {
    if (this.session) await this.session.end();
  }

  // Reads this XR frame's poses into this.pose; returns it (null without a viewer pose).
  read(frame) {
    const ref = this.renderer.xr.getReferenceSpace();
    if (!frame || !ref) return null;
    const viewer = frame.getViewerPose(ref);
    const p = this.pose;
    p.valid.head = !!viewer;
    if (viewer) copyTransform(viewer.transform, p.head);
    p.valid.left = false;
    p.valid.right = false;
    p.tracked.left = p.tracked.right = false;
    p.hands.left = p.hands.right = null;
    p.talk = false;
    for (const source of frame.session.inputSources) {
      const side = source.handedness;
      if (side !== 'left' && side !== 'right') continue;
      if (source.hand && this.readHand(frame, source, ref, side)) continue;
      const space = source.gripSpace ?? source.targetRaySpace;
      const pose = space && frame.getPose(space, ref);
      if (!pose) continue;
      copyTransform(pose.transform, p[side]);
      gripToWrist(p[side]);
      p.valid[side] = true;
      const buttons = source.gamepad?.buttons ?? [];
      p.buttons[`${side}_trigger`] = toByte(buttons[0]?.value);
      p.buttons[`${side}_grip`] = toByte(buttons[1]?.value);
      // xr-standard mapping: 4 is the lower face button (A on the right controller, X on the left).
      if (buttons[4]?.pressed) p.talk = true;
    }
    return viewer ? p : null;
  }

  // A tracked hand: false when a joint has no pose this frame (the controller path then tries).
  readHand(frame, source, ref, side) {
    const joints = {};
    for (const [name, space] of source.hand) {
      const pose = frame.getJointPose(space, ref);
      if (!pose) return false;
      joints[name] = pose.transform.matrix;
    }
    const p = this.pose;
    const wrist = wristPose(joints);
    for (let i = 0; i < 3; i++) p[side].position[i] = wrist.position[i];
    for (let i = 0; i < 4; i++) p[side].rotation[i] = wrist.rotation[i];
    p.valid[side] = true;
    p.hands[side] = handCurls(joints);
    p.tracked[side] = true;
    // A hand's only button is its pinch (select): it stands in for the trigger.
    p.buttons[`${side}_trigger`] = toByte(source.gamepad?.buttons?.[0]?.value);
    p.buttons[`${side}_grip`] = 0;
    return true;
  }
}

function copyTransform(t, out) {
  out.position[0] = t.position.x;
  out.position[1] = t.position.y;
  out.position[2] = t.position.z;
  out.rotation[0] = t.orientation.x;
  out.rotation[1] = t.orientation.y;
  out.rotation[2] = t.orientation.z;
  out.rotation[3] = t.orientation.w;
}

const _hq = new THREE.Quaternion();
const _hv = new THREE.Vector3();
function gripToWrist(pose) {
  _hq.fromArray(pose.rotation).multiply(GRIP_TO_HAND);
  _hv.set(0, 0, WRIST_BEHIND_FIST).applyQuaternion(_hq);
  pose.position[0] += _hv.x;
  pose.position[1] += _hv.y;
  pose.position[2] += _hv.z;
  _hq.toArray(pose.rotation);
}

function toByte(v) {
  return Math.max(0, Math.min(255, Math.round((v ?? 0) * 255)));
}

// Places a tracking-space pose in the room: world = placement * tracked.
const _m = new THREE.Matrix4();
const _p = new THREE.Vector3();
const _q = new THREE.Quaternion();
const _s = new THREE.Vector3(1, 1, 1);
export function placePose(placement, tracked, out) {
  _m.compose(_p.fromArray(tracked.position), _q.fromArray(tracked.rotation), _s).premultiply(placement);
  _m.decompose(_p, _q, _s);
  out.position = _p.toArray(out.position ?? []);
  out.rotation = _q.toArray(out.rotation ?? []);
  return out;
}
