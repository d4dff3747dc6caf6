// Avatar models: loads each catalog GLB once, makes one posable instance per user, and applies a
// snapshot entry following the contract of DESIGN.md: world = T(root_position) * R(root_rotation) *
// S(scale) above the model's scene roots, then the model's node hierarchy with rest TRS except that
// slot nodes take the sent rotation and the hips node the sent translation.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import * as SkeletonUtils from 'three/addons/utils/SkeletonUtils.js';

const FINGERS = ['Thumb', 'Index', 'Middle', 'Ring', 'Little'];

export class AvatarLibrary {
  constructor(catalog) {
    this.catalog = new Map(catalog.map((a) => [a.id, a]));
    this.loading = new Map();
    this.loader = new GLTFLoader();
  }

  get defaultId() {
    return this.catalog.keys().next().value;
  }

  info(id) {
    return this.catalog.get(id) ?? this.catalog.get(this.defaultId);
  }

  // -> Promise<{info, scene, nodeIndex: Map<Object3D, number>}>, cached per avatar id.
  load(id) {
    const info = this.info(id);
    if (!info) return Promise.reject(new Error('empty avatar catalog'));
    if (!this.loading.has(info.id)) {
      const p = this.loader.loadAsync(info.url).then((gltf) => {
        const nodeIndex = new Map();
        for (const [object, assoc] of gltf.parser.associations) {
          if (object.isObject3D && assoc && assoc.nodes !== undefined && !nodeIndex.has(object)) nodeIndex.set(object, assoc.nodes);
        }
        return { info, scene: gltf.scene, nodeIndex };
      });
      this.loading.set(info.id, p);
    }
    return this.loading.get(info.id);
  }

  async instantiate(id) {
    return new AvatarInstance(await this.load(id));
  }
}

export class AvatarInstance {
  constructor({ info, scene, nodeIndex }) {
    this.info = info;
    this.id = info.id;
    this.root = new THREE.Group();
    this.root.name = `avatar:${info.id}`;
    this.model = SkeletonUtils.clone(scene);
    this.root.add(this.model);
    // The clone has the same structure: walk both in step to find each glTF node's copy.
    this.nodes = [];
    const a = [];
    const b = [];
    scene.traverse((o) => a.push(o));
    this.model.traverse((o) => b.push(o));
    a.forEach((o, i) => {
      const n = nodeIndex.get(o);
      if (n !== undefined && this.nodes[n] === undefined) this.nodes[n] = b[i];
    });
    this.meshes = [];
    this.model.traverse((o) => {
      if (o.isMesh) {
        o.frustumCulled = false;  // skinned bounds do not follow the pose
        o.castShadow = true;
        this.meshes.push(o);
      }
    });
    this.rest = new Map();
    for (const n of this.nodes) if (n) this.rest.set(n, { q: n.quaternion.clone(), p: n.position.clone() });
    this.slot = {};
    for (const [slot, b2] of Object.entries(info.bones ?? {})) if (this.nodes[b2.node]) this.slot[slot] = this.nodes[b2.node];
    this.boneOrder = (info.bone_order ?? []).map((s) => this.slot[s] ?? null);
    this.hips = this.slot.hips ?? null;
    this.fingers = this.findFingers();
    this.headHidden = false;
  }

  // Finger chains from the finger slots: each joint curls about an axis across the finger,
  // turning it toward the palm. Axes are computed once in the rest pose, in each parent's frame.
  findFingers() {
    this.model.updateMatrixWorld(true);
    const up = new THREE.Vector3(...(this.info.up ?? [0, 1, 0])).normalize();
    const chains = { left: [], right: [] };
    for (const side of ['left', 'right']) {
      for (const f of FINGERS) {
        const first = this.slot[side + f];
        if (!first) continue;
        const joints = [];
        for (let n = first; n && joints.length < 4; n = n.children.find((c) => c.isBone || c.children.length) ?? null) joints.push(n);
        const tip = joints[joints.length - 1];
        const a = new THREE.Vector3().setFromMatrixPosition(first.matrixWorld);
        const t = new THREE.Vector3().setFromMatrixPosition(tip.matrixWorld);
        if (tip === first) {
          const hand = first.parent;
          a.setFromMatrixPosition(hand.matrixWorld);
          t.setFromMatrixPosition(first.matrixWorld);
        }
        const dir = t.sub(a).normalize();
        // The palm faces down for a T-pose and inwards for arms hanging down: the component of
        // "down" across the finger; fall back to the body's forward when the finger is vertical.
        const palm = up.clone().negate().addScaledVector(dir, up.dot(dir));
        if (palm.lengthSq() < 1e-4) palm.set(...(this.info.forward ?? [0, 0, 1]));
        palm.normalize();
        const axisWorld = new THREE.Vector3().crossVectors(dir, palm).normalize();
        const thumb = f === 'Thumb';
        for (const j of joints) {
          const parentQ = new THREE.Quaternion();
          j.parent.getWorldQuaternion(parentQ);
          const axis = axisWorld.clone().applyQuaternion(parentQ.invert()).normalize();
          chains[side].push({ node: j, axis, max: thumb ? 0.6 : 1.2 });
        }
      }
    }
    return chains;
  }

  // e: a decoded (possibly interpolated) snapshot entry with bones in the catalog's bone_order.
  apply(e) {
    this.root.position.set(e.root_position[0], e.root_position[1], e.root_position[2]);
    this.root.quaternion.set(e.root_rotation[0], e.root_rotation[1], e.root_rotation[2], e.root_rotation[3]);
    this.root.scale.setScalar(e.scale);
    const n = Math.min(e.bones.length, this.boneOrder.length);
    for (let i = 0; i < n; i++) {
      const node = this.boneOrder[i];
      const q = e.bones[i];
      if (node) node.quaternion.set(q[0], q[1], q[2], q[3]);
    }
    if (this.hips) this.hips.position.set(e.hips_translation[0], e.hips_translation[1], e.hips_translation[2]);
    const b = e.buttons ?? {};
    this.curl('left', Math.max(b.left_grip ?? 0, (b.left_trigger ?? 0) * 0.6) / 255);
    this.curl('right', Math.max(b.right_grip ?? 0, (b.right_trigger ?? 0) * 0.6) / 255);
    if (this.headHidden) this.setHeadScale(0.001);
    this.root.updateMatrixWorld(true);
  }

  curl(side, amount) {
    for (const { node, axis, max } of this.fingers[side]) {
      const rest = this.rest.get(node);
      if (!rest) continue;
      _q.setFromAxisAngle(axis, amount * max);
      node.quaternion.copy(_q).multiply(rest.q);
    }
  }

  setHeadScale(s) {
    if (this.slot.head) this.slot.head.scale.setScalar(s);
  }

  // First person: the wearer's own head is not drawn (it would fill the camera).
  hideHead(hidden) {
    this.headHidden = hidden;
    this.setHeadScale(hidden ? 0.001 : 1);
  }

  worldOf(slot, out = new THREE.Vector3()) {
    const n = this.slot[slot];
    return n ? n.getWorldPosition(out) : null;
  }

  // Skinned meshes upload their bone matrices once per render: after a change between renders
  // (the mirror draws the head, the main view hides it), refresh them by hand.
  refreshSkin() {
    this.root.updateMatrixWorld(true);
    for (const m of this.meshes) if (m.isSkinnedMesh) m.skeleton.update();
  }

  dispose() {
    this.root.removeFromParent();
  }
}

const _q = new THREE.Quaternion();
