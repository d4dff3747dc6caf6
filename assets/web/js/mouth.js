// The avatar's mouth follows its voice: the decoded level (RMS) opens it. What opens a mouth
// depends on the model, found once per avatar instance, in this order:
//   1. the VRM 1.0 expression `aa` (VRMC_vrm.expressions.preset.aa.morphTargetBinds: node, index, weight)
//   2. the VRM 0.x blend shape group with preset `a` (VRM.blendShapeMaster: mesh, index, weight 0-100)
//   3. a morph target named as an open mouth (ARKit `jawOpen`, Ready Player Me `mouthOpen`, `viseme_aa`)
//   4. a jaw bone (a node named like "jaw"), turned down about the axis across it
//   else nothing moves (most bundled avatars: they have no face rig).
import * as THREE from 'three';

const MORPH_NAMES = [/^jawopen$/i, /^mouthopen$/i, /^viseme_aa$/i, /^(fcl_mth_)?a$/i, /^aa$/i];
const JAW_OPEN_RAD = 0.35;
const ATTACK_S = 0.04;   // the mouth opens fast...
const RELEASE_S = 0.12;  // ...and closes a little slower, as jaws do

// -> {kind, set(open 0..1)} or null.
export function findMouth(inst) {
  const json = inst.gltf ?? {};
  // 1. VRM 1.0 `aa`.
  const aa = json.extensions?.VRMC_vrm?.expressions?.preset?.aa;
  if (aa?.morphTargetBinds?.length) {
    const binds = aa.morphTargetBinds.flatMap((b) => primitivesOfNode(inst, b.node).map((m) => ({ m, index: b.index, weight: b.weight ?? 1 })));
    if (binds.length) return morphDriver('vrm-aa', binds, !!aa.isBinary);
  }
  // 2. VRM 0.x `a`.
  const groups = json.extensions?.VRM?.blendShapeMaster?.blendShapeGroups ?? [];
  const a = groups.find((g) => g.presetName === 'a') ?? groups.find((g) => /^a$/i.test(g.name ?? ''));
  if (a?.binds?.length) {
    const binds = a.binds.flatMap((b) => (inst.primitives[b.mesh] ?? []).map((m) => ({ m, index: b.index, weight: (b.weight ?? 100) / 100 })));
    if (binds.length) return morphDriver('vrm0-a', binds, !!a.isBinary);
  }
  // 3. A morph target by name.
  for (const re of MORPH_NAMES) {
    const binds = [];
    inst.root.traverse((o) => {
      const dict = o.morphTargetDictionary;
      if (!dict) return;
      for (const [name, index] of Object.entries(dict)) if (re.test(name)) binds.push({ m: o, index, weight: 1 });
    });
    if (binds.length) return morphDriver('morph', binds, false);
  }
  // 4. A jaw bone.
  let jaw = null;
  inst.root.traverse((o) => { if (!jaw && /jaw/i.test(o.name) && !/end$/i.test(o.name)) jaw = o; });
  if (jaw) return jawDriver(jaw, inst);
  return null;
}

// The meshes three.js made of a glTF node's mesh (one per primitive).
function primitivesOfNode(inst, node) {
  const n = inst.nodes[node];
  const mesh = inst.gltf?.nodes?.[node]?.mesh;
  if (!n || mesh === undefined) return [];
  return (inst.primitives[mesh] ?? []).filter((m) => m === n || m.parent === n);
}

function morphDriver(kind, binds, binary) {
  return {
    kind,
    set(open) {
      const v = binary ? (open > 0.5 ? 1 : 0) : open;
      for (const { m, index, weight } of binds) if (m.morphTargetInfluences) m.morphTargetInfluences[index] = v * weight;
    },
  };
}

// The jaw turns about the axis across the bone and the model's down: open moves its tip (its
// first child, else its own +Y) down, whichever way the rig points its bones.
function jawDriver(jaw, inst) {
  inst.model.updateMatrixWorld(true);
  const rest = jaw.quaternion.clone();
  const tip = jaw.children.find((c) => c.position.lengthSq() > 1e-10)?.position.clone() ?? new THREE.Vector3(0, 1, 0);
  const down = new THREE.Vector3(...(inst.info.up ?? [0, 1, 0])).negate();
  // down in the jaw's local frame (directions only: the inverse of its world rotation)
  const q = jaw.getWorldQuaternion(new THREE.Quaternion()).invert();
  down.applyQuaternion(q);
  const axis = new THREE.Vector3().crossVectors(tip.normalize(), down);
  if (axis.lengthSq() < 1e-6) axis.set(1, 0, 0);
  axis.normalize();
  const turn = new THREE.Quaternion();
  return {
    kind: 'jaw',
    set(open) {
      jaw.quaternion.copy(rest).multiply(turn.setFromAxisAngle(axis, open * JAW_OPEN_RAD));
    },
  };
}

// The mouth's opening from the level heard: -50 dBFS closed, -15 dBFS wide open.
export function openFromLevel(rms) {
  if (!(rms > 0)) return 0;
  return Math.min(1, Math.max(0, (20 * Math.log10(rms) + 50) / 35));
}

export class Mouth {
  constructor(inst) {
    this.driver = findMouth(inst);
    this.open = 0;
  }

  get kind() {
    return this.driver?.kind ?? null;
  }

  // level: the decoded RMS playing now; dt: seconds since the last frame.
  update(level, dt) {
    const want = openFromLevel(level);
    const tau = want > this.open ? ATTACK_S : RELEASE_S;
    this.open += (want - this.open) * (1 - Math.exp(-dt / tau));
    if (this.open < 1e-3) this.open = 0;
    this.driver?.set(this.open);
  }
}
