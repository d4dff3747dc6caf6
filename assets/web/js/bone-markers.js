// The recognised bones of an avatar drawn over its model: a small sphere at each slot's node, the
// left side in one colour, the right in another, the centre line in a third, so that an uploader
// sees at a glance what the server made of the skeleton (a left arm marked as right shows at once).
import * as THREE from 'three';
import { slotSide } from './avatar-upload.js';

export const MARKER_COLOURS = { left: 0xff9f1c, right: 0x2ec4f1, centre: 0xf037a5 };

export class BoneMarkers {
  // instance: an AvatarInstance (its `slot` maps each catalog slot to the three.js object of that
  // glTF node). radius: in world metres, whatever the model's own scale.
  constructor(instance, { radius = 0.03 } = {}) {
    this.group = new THREE.Group();
    this.group.name = `bone-markers:${instance.id}`;
    // Drawn after everything and without the depth test: visible through the mesh, which is the
    // point (most bones are inside the body).
    this.group.renderOrder = 999;
    this.markers = [];
    this.counts = { left: 0, right: 0, centre: 0 };
    const geometry = new THREE.SphereGeometry(radius, 12, 8);
    const materials = {};
    for (const [side, colour] of Object.entries(MARKER_COLOURS)) {
      materials[side] = new THREE.MeshBasicMaterial({ color: colour, depthTest: false, depthWrite: false, transparent: true, opacity: 0.95 });
    }
    for (const [slot, node] of Object.entries(instance.slot)) {
      const side = slotSide(slot);
      const mesh = new THREE.Mesh(geometry, materials[side]);
      mesh.name = `marker:${slot}`;
      mesh.renderOrder = 999;
      mesh.frustumCulled = false;
      this.group.add(mesh);
      this.markers.push({ slot, side, node, mesh });
      this.counts[side]++;
    }
    this.geometry = geometry;
    this.materials = Object.values(materials);
  }

  // Markers sit in world space (not under the bones) so that a bone's own scale, often 0.01 or 100
  // in exported rigs, does not shrink or blow them up: call after the avatar moved, before a render.
  update() {
    for (const m of this.markers) {
      m.node.updateWorldMatrix(true, false);
      m.mesh.position.setFromMatrixPosition(m.node.matrixWorld);
    }
  }

  dispose() {
    this.group.removeFromParent();
    this.geometry.dispose();
    for (const m of this.materials) m.dispose();
  }
}
