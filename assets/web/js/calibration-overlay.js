// The calibration step's prompt inside VR: HTML is not shown in an immersive session, so the text
// is drawn on a canvas and shown on a small panel carried by the camera (head-locked, a little
// below the line of sight so it does not hide the room or the mirror while the user holds the T).
import * as THREE from 'three';

// Its own layer: the camera (and so the XR eyes, which inherit its layers) sees it, the mirror's
// camera does not (no floating panel in the reflection).
const OVERLAY_LAYER = 3;

export class CalibrationOverlay {
  constructor(camera) {
    this.canvas = document.createElement('canvas');
    this.canvas.width = 512;
    this.canvas.height = 192;
    this.texture = new THREE.CanvasTexture(this.canvas);
    this.texture.colorSpace = THREE.SRGBColorSpace;
    const material = new THREE.MeshBasicMaterial({
      map: this.texture, transparent: true, depthTest: false, depthWrite: false, toneMapped: false, fog: false,
    });
    this.mesh = new THREE.Mesh(new THREE.PlaneGeometry(0.56, 0.21), material);
    this.mesh.name = 'calibration-overlay';
    this.mesh.position.set(0, -0.18, -0.9);
    this.mesh.rotation.x = 0.2;  // faces the eyes, which look down at it
    this.mesh.renderOrder = 20;  // over everything (no depth test)
    this.mesh.layers.set(OVERLAY_LAYER);
    this.mesh.visible = false;
    camera.layers.enable(OVERLAY_LAYER);
    camera.add(this.mesh);
    this.drawn = '';
  }

  get visible() {
    return this.mesh.visible;
  }

  // title, detail: text lines; progress: 0..1 for the bar, or null for none.
  show(title, detail, progress = null) {
    this.mesh.visible = true;
    // Redraw (and re-upload the texture) only when something shows differently.
    const bar = progress === null ? null : Math.round(progress * 50);
    const key = `${title}\n${detail}\n${bar}`;
    if (key === this.drawn) return;
    this.drawn = key;
    const g = this.canvas.getContext('2d');
    const { width: w, height: h } = this.canvas;
    g.clearRect(0, 0, w, h);
    g.fillStyle = 'rgba(10, 12, 20, 0.8)';
    g.beginPath();
    g.roundRect(4, 4, w - 8, h - 8, 24);
    g.fill();
    g.textAlign = 'center';
    g.textBaseline = 'middle';
    g.fillStyle = '#fff';
    g.font = '600 34px system-ui, sans-serif';
    g.fillText(title, w / 2, 58, w - 40);
    g.fillStyle = '#c8d0e0';
    g.font = '24px system-ui, sans-serif';
    g.fillText(detail, w / 2, 108, w - 40);
    if (bar !== null) {
      g.fillStyle = 'rgba(255, 255, 255, 0.2)';
      g.fillRect(56, 142, w - 112, 14);
      g.fillStyle = '#6fd08c';
      g.fillRect(56, 142, (w - 112) * bar / 50, 14);
    }
    this.texture.needsUpdate = true;
  }

  hide() {
    this.mesh.visible = false;
  }
}
