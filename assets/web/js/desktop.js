// Desktop mode, for anyone without a headset: drag to look, W A S D to walk, Q E (or the arrow
// keys) to turn, and a hand that follows the mouse (the right one; Shift: the left one). Produces
// the same head / left / right poses a headset would, directly in room space.
import * as THREE from 'three';

const EYE_HEIGHT = 1.6;
const WALK_SPEED = 1.6;   // m/s
const TURN_SPEED = 1.8;   // rad/s
const REACH = 0.5;        // how far in front of the eyes the mouse hand goes, metres

export class DesktopControls {
  constructor(element) {
    this.element = element;
    this.position = new THREE.Vector3(0, EYE_HEIGHT, 0);
    this.yaw = 0;      // about +Y; 0 looks toward -Z
    this.pitch = 0;
    this.keys = new Set();
    this.mouse = new THREE.Vector2(0.3, -0.7);  // normalised device coordinates
    this.dragging = false;
    this.left = false;   // Shift: the mouse moves the left hand
    this.enabled = true;
    this.pose = {
      head: { position: [0, EYE_HEIGHT, 0], rotation: [0, 0, 0, 1] },
      left: { position: [0, 0, 0], rotation: [0, 0, 0, 1] },
      right: { position: [0, 0, 0], rotation: [0, 0, 0, 1] },
      buttons: { left_grip: 0, left_trigger: 0, right_grip: 0, right_trigger: 0 },
      valid: { head: true, left: true, right: true },
    };
    this.install();
  }

  place(x, z, yaw) {
    this.position.set(x, EYE_HEIGHT, z);
    this.yaw = yaw;
    this.pitch = 0;
  }

  install() {
    const el = this.element;
    let last = null;
    el.addEventListener('pointerdown', (e) => {
      this.dragging = true;
      last = [e.clientX, e.clientY];
      el.setPointerCapture?.(e.pointerId);
    });
    el.addEventListener('pointerup', (e) => {
      this.dragging = false;
      el.releasePointerCapture?.(e.pointerId);
    });
    el.addEventListener('pointermove', (e) => {
      if (this.dragging && last) {
        this.yaw -= (e.clientX - last[0]) * 0.005;
        this.pitch = THREE.MathUtils.clamp(this.pitch - (e.clientY - last[1]) * 0.005, -1.3, 1.3);
        last = [e.clientX, e.clientY];
      } else {
        const r = el.getBoundingClientRect();
        this.mouse.set(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
      }
    });
    addEventListener('keydown', (e) => {
      if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
      this.keys.add(e.code);
      this.left = e.shiftKey;
    });
    addEventListener('keyup', (e) => {
      this.keys.delete(e.code);
      this.left = e.shiftKey;
    });
    addEventListener('blur', () => this.keys.clear());
    el.addEventListener('contextmenu', (e) => e.preventDefault());
  }

  // Advances by dt seconds; camera gives the projection for the mouse ray. Returns this.pose.
  update(dt, camera) {
    const k = this.keys;
    const turn = (k.has('KeyQ') || k.has('ArrowLeft') ? 1 : 0) - (k.has('KeyE') || k.has('ArrowRight') ? 1 : 0);
    this.yaw += turn * TURN_SPEED * dt;
    const fwd = (k.has('KeyW') || k.has('ArrowUp') ? 1 : 0) - (k.has('KeyS') || k.has('ArrowDown') ? 1 : 0);
    const side = (k.has('KeyD') ? 1 : 0) - (k.has('KeyA') ? 1 : 0);
    if (fwd || side) {
      const s = Math.sin(this.yaw);
      const c = Math.cos(this.yaw);
      // forward is -Z turned by yaw; right is +X turned by yaw
      const dx = -s * fwd + c * side;
      const dz = -c * fwd - s * side;
      const n = Math.hypot(dx, dz);
      this.position.x = THREE.MathUtils.clamp(this.position.x + (dx / n) * WALK_SPEED * dt, -20, 20);
      this.position.z = THREE.MathUtils.clamp(this.position.z + (dz / n) * WALK_SPEED * dt, -20, 20);
    }
    const head = _e.set(this.pitch, this.yaw, 0, 'YXZ');
    _qHead.setFromEuler(head);
    this.position.toArray(this.pose.head.position);
    _qHead.toArray(this.pose.head.rotation);

    // The mouse hand: on the ray through the cursor, REACH from the eyes, fingers along the ray.
    camera.updateMatrixWorld();
    _ray.set(this.mouse.x, this.mouse.y, 0.5).unproject(camera).sub(camera.position).normalize();
    const active = this.left ? 'left' : 'right';
    const idle = this.left ? 'right' : 'left';
    _v.copy(this.position).addScaledVector(_ray, REACH);
    _v.y = Math.max(_v.y, this.position.y - 0.75);
    this.handPose(this.pose[active], _v, _ray);
    // The other hand rests low in front, fingers forward and down.
    _yaw.setFromAxisAngle(_up, this.yaw);
    _v.set(idle === 'left' ? -0.2 : 0.2, -0.6, -0.22).applyQuaternion(_yaw).add(this.position);
    _dir.set(0, -0.7, -1).normalize().applyQuaternion(_yaw);
    this.handPose(this.pose[idle], _v, _dir);
    const grip = k.has('KeyF') || k.has('Space') ? 255 : 0;
    this.pose.buttons[`${active}_grip`] = grip;
    this.pose.buttons[`${idle}_grip`] = 0;
    return this.pose;
  }

  handPose(out, position, direction) {
    position.toArray(out.position);
    // -Z along the fingers, +Y roughly up.
    _m.lookAt(_zero, direction, _up);
    _qHand.setFromRotationMatrix(_m);
    _qHand.toArray(out.rotation);
  }
}

const _e = new THREE.Euler();
const _qHead = new THREE.Quaternion();
const _qHand = new THREE.Quaternion();
const _yaw = new THREE.Quaternion();
const _ray = new THREE.Vector3();
const _v = new THREE.Vector3();
const _dir = new THREE.Vector3();
const _m = new THREE.Matrix4();
const _zero = new THREE.Vector3();
const _up = new THREE.Vector3(0, 1, 0);
