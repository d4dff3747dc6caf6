// Avatar models: loads each catalog GLB once, makes one posable instance per user, and applies a
// snapshot entry following the contract of DESIGN.md: world = T(root_position) * R(root_rotation) *
// S(scale) above the model's scene roots, then the model's node hierarchy with rest TRS except that
// slot nodes take the sent rotation and the hips node the sent translation.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import * as SkeletonUtils from 'three/addons/utils/SkeletonUtils.js';
import { curlsFromButtons } from './hand-curls.js';

const FINGERS = ['Thumb', 'Index', 'Middle', 'Ring', 'Little'];
const FINGER_NAMES = ['thumb', 'index', 'middle', 'ring', 'little'];

export class AvatarLibrary extends EventTarget {
  // fetchEntry: (id) => Promise<catalog entry | null>, to find avatars uploaded after the page
  // loaded (or, in a cluster, on another node: the server fetches those from the shared store).
  constructor(catalog, { fetchEntry = null } = {}) {
    super();
    this.catalog = new Map(catalog.map((a) => [a.id, a]));
    this.loading = new Map();
    this.lookups = new Map();  // unknown id -> {done}, one entry fetch each
    this.fetchEntry = fetchEntry;
    this.loader = new GLTFLoader();
  }

  // The server's default (its catalog entry says "default"), else the first bundled avatar:
  // someone's upload (the catalog lists them too) is nobody's default.
  get defaultId() {
    for (const a of this.catalog.values()) if (a.default) return a.id;
    for (const a of this.catalog.values()) if (!a.uploaded) return a.id;
    return this.catalog.keys().next().value;
  }

  info(id) {
    return this.catalog.get(id) ?? this.catalog.get(this.defaultId);
  }

  // A catalog entry new to this page (an upload's answer, or a re-fetched catalog's): an 'added'
  // event with {detail: entry} so that the avatar lists can grow.
  add(entry) {
    if (!entry?.id || this.catalog.has(entry.id)) return false;
    const { report, ...info } = entry;  // the report is the uploader's, not the catalog's
    this.catalog.set(info.id, info);
    this.dispatchEvent(new CustomEvent('added', { detail: info }));
    return true;
  }

  // An id that is not in the catalog, usually a peer wearing an avatar uploaded after this page
  // loaded: ask the server for that entry once, however often it is asked (every snapshot asks).
  // -> 'known' | 'pending' (then() runs when the fetch is done) | 'missing' (asked, not there).
  lookup(id, then = () => {}) {
    if (this.catalog.has(id)) return 'known';
    let l = this.lookups.get(id);
    if (!l) {
      l = { done: !this.fetchEntry };
      this.lookups.set(id, l);
      if (this.fetchEntry) {
        this.fetchEntry(id)
          .then((entry) => { if (entry) this.add(entry); })
          .catch((e) => console.warn(`embody: catalog entry fetch for ${id} failed`, e))
          .finally(() => { l.done = true; then(); });
      }
    }
    return this.catalog.has(id) ? 'known' : l.done ? 'missing' : 'pending';
  }

  // -> Promise<{info, scene, nodeIndex, meshIndex, json}>, cached per avatar id: nodeIndex maps
  // scene objects to glTF node indices, meshIndex the meshes three.js made of each primitive to
  // their glTF mesh index, json is the file's glTF JSON (its extensions: VRM expressions).
  load(id) {
    const info = this.info(id);
    if (!info) return Promise.reject(new Error('empty avatar catalog'));
    if (!this.loading.has(info.id)) {
      const p = this.loader.loadAsync(info.url).then((gltf) => {
        const nodeIndex = new Map();
        const meshIndex = new Map();
        for (const [object, assoc] of gltf.parser.associations) {
          if (object.isObject3D && assoc && assoc.nodes !== undefined && !nodeIndex.has(object)) nodeIndex.set(object, assoc.nodes);
          if (object.isMesh && assoc && assoc.primitives !== undefined) meshIndex.set(object, assoc.meshes);
        }
        return { info, scene: gltf.scene, nodeIndex, meshIndex, json: gltf.parser.json };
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
  constructor({ info, scene, nodeIndex, meshIndex = new Map(), json = null }) {
    this.info = info;
    this.id = info.id;
    this.root = new THREE.Group();
    this.root.name = `avatar:${info.id}`;
    this.model = SkeletonUtils.clone(scene);
    this.root.add(this.model);
    // The clone has the same structure: walk both in step to find each glTF node's copy.
    this.nodes = [];
    this.primitives = [];  // glTF mesh index -> this instance's three.js meshes of it (mouth.js)
    this.gltf = json;
    const a = [];
    const b = [];
    scene.traverse((o) => a.push(o));
    this.model.traverse((o) => b.push(o));
    a.forEach((o, i) => {
      const n = nodeIndex.get(o);
      if (n !== undefined && this.nodes[n] === undefined) this.nodes[n] = b[i];
      const m = meshIndex.get(o);
      if (m !== undefined) (this.primitives[m] ??= []).push(b[i]);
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
    this.fingers = info.fingers ? this.catalogFingers(info.fingers) : this.findFingers();
    this.stretched = { left: this.armStretchNodes('left'), right: this.armStretchNodes('right') };
    this.headHidden = false;
  }

  // The catalog's finger rig (README, "The avatar catalog"; measured by the server, so every client
  // poses a pinch the same): per side, joints {node, finger, base, axis, open, max, spreadAxis, spreadMax}.
  catalogFingers(rig) {
    const chains = { left: [], right: [] };
    for (const side of ['left', 'right']) {
      for (const f of rig[side] ?? []) {
        f.joints.forEach((j, k) => {
          const node = this.nodes[j.node];
          if (!node) return;
          chains[side].push({
            node, finger: FINGER_NAMES.indexOf(f.finger), base: k === 0, last: k === f.joints.length - 1,
            axis: new THREE.Vector3(...j.curl_axis), open: j.open ?? 0, max: j.max_curl,
            spreadAxis: j.spread_axis ? new THREE.Vector3(...j.spread_axis) : null, spreadMax: j.max_spread ?? 0,
          });
        });
      }
    }
    return chains;
  }

  // Without a catalog rig (an older server): each finger curls about an axis across it, toward
  // "down" across the finger (the palm of a T or A pose), found once in the rest pose.
  findFingers() {
    this.model.updateMatrixWorld(true);
    const up = new THREE.Vector3(...(this.info.up ?? [0, 1, 0])).normalize();
    const chains = { left: [], right: [] };
    for (const side of ['left', 'right']) {
      FINGERS.forEach((f, fi) => {
        const first = this.slot[side + f];
        if (!first) return;
        const joints = [];
        for (let n = first; n && joints.length < 3; n = n.children.find((c) => c.isBone || c.children.length) ?? null) joints.push(n);
        const tip = joints[joints.length - 1];
        const a = new THREE.Vector3().setFromMatrixPosition(first.matrixWorld);
        const t = new THREE.Vector3().setFromMatrixPosition(tip.matrixWorld);
        if (tip === first) {
          a.setFromMatrixPosition(first.parent.matrixWorld);
          t.setFromMatrixPosition(first.matrixWorld);
        }
        const dir = t.sub(a).normalize();
        const palm = up.clone().negate().addScaledVector(dir, up.dot(dir));
        if (palm.lengthSq() < 1e-4) palm.set(...(this.info.forward ?? [0, 0, 1]));
        palm.normalize();
        const axisWorld = new THREE.Vector3().crossVectors(dir, palm).normalize();
        joints.forEach((j, k) => {
          const parentQ = new THREE.Quaternion();
          j.parent.getWorldQuaternion(parentQ);
          const axis = axisWorld.clone().applyQuaternion(parentQ.invert()).normalize();
          chains[side].push({ node: j, finger: fi, base: k === 0, last: k === joints.length - 1, axis, open: 0,
            max: fi === 0 ? 0.6 : 1.2, spreadAxis: null, spreadMax: 0 });
        });
      });
    }
    return chains;
  }

  // The nodes whose rest translation an arm stretch scales: every child of the chain from the
  // upper arm down to the hand (excluded; an arm without a hand: down to the forearm, included).
  armStretchNodes(side) {
    const upper = this.slot[`${side}UpperArm`];
    const end = this.slot[`${side}Hand`]?.parent ?? this.slot[`${side}LowerArm`];
    if (!upper || !end) return [];
    const chain = [];
    for (let n = end; n; n = n.parent) {
      chain.push(n);
      if (n === upper) break;
    }
    if (chain[chain.length - 1] !== upper) return [];
    const out = [];
    for (const n of chain) for (const c of n.children) if (this.rest.has(c)) out.push({ node: c, p: this.rest.get(c).p });
    return out;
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
    const stretch = e.arm_stretch ?? [1, 1];
    this.stretch('left', stretch[0] ?? 1);
    this.stretch('right', stretch[1] ?? 1);
    const b = e.buttons ?? {};
    this.poseFingers('left', e.hands?.left ?? curlsFromButtons(b.left_grip ?? 0, b.left_trigger ?? 0));
    this.poseFingers('right', e.hands?.right ?? curlsFromButtons(b.right_grip ?? 0, b.right_trigger ?? 0));
    if (this.headHidden) this.setHeadScale(0.001);
    this.root.updateMatrixWorld(true);
  }

  stretch(side, f) {
    for (const { node, p } of this.stretched[side]) node.position.copy(p).multiplyScalar(f);
  }

  // curls: [[curl_base, curl_tip, spread] x 5], thumb first. A joint's local rotation is
  // axisAngle(spreadAxis, spread / 127 * spreadMax) * axisAngle(axis, open + c / 255 * max) * rest,
  // as common/ik/finger_rig.cpp pose_fingers computes it.
  poseFingers(side, curls) {
    for (const j of this.fingers[side]) {
      const rest = this.rest.get(j.node);
      const c = curls[j.finger];
      if (!rest || !c) continue;
      _q.setFromAxisAngle(j.axis, j.open + ((j.base ? c[0] : c[1]) / 255) * j.max);
      if (j.base && j.spreadAxis) _q.premultiply(_s.setFromAxisAngle(j.spreadAxis, (Math.max(-127, c[2]) / 127) * j.spreadMax));
      j.node.quaternion.copy(_q).multiply(rest.q);
    }
  }

  // World positions of each finger's tip (its last joint's first child, else the joint), for tests.
  fingerTips() {
    const out = { left: {}, right: {} };
    for (const side of ['left', 'right']) {
      for (const j of this.fingers[side]) {
        if (!j.last) continue;
        const tip = j.node.children.find((c) => this.rest.has(c)) ?? j.node;
        out[side][FINGER_NAMES[j.finger]] = tip.getWorldPosition(new THREE.Vector3()).toArray();
      }
    }
    return out;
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
const _s = new THREE.Quaternion();
