// Name tags that float above each avatar's head and always face the viewer (sprites), with a
// voice mark: a green dot and rim while that person is heard, a red crossed dot when this
// listener muted them.
import * as THREE from 'three';

export function makeNameplate(text) {
  const canvas = document.createElement('canvas');
  canvas.width = 256;
  canvas.height = 64;
  const texture = new THREE.CanvasTexture(canvas);
  texture.colorSpace = THREE.SRGBColorSpace;
  const material = new THREE.SpriteMaterial({ map: texture, depthWrite: false, transparent: true });
  const sprite = new THREE.Sprite(material);
  sprite.scale.set(0.48, 0.12, 1);
  sprite.renderOrder = 10;
  const state = { text, speaking: false, muted: false };
  sprite.userData.voice = state;
  sprite.userData.setText = (t) => {
    state.text = t;
    draw(canvas, texture, state);
  };
  // Redraws only on a change: called every frame.
  sprite.userData.setVoice = (speaking, muted) => {
    if (state.speaking === !!speaking && state.muted === !!muted) return;
    state.speaking = !!speaking;
    state.muted = !!muted;
    draw(canvas, texture, state);
  };
  sprite.userData.setText(text);
  return sprite;
}

function draw(canvas, texture, { text, speaking, muted }) {
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  g.fillStyle = 'rgba(10, 12, 20, 0.7)';
  const r = 18;
  g.beginPath();
  g.roundRect(2, 6, canvas.width - 4, canvas.height - 12, r);
  g.fill();
  const mark = speaking || muted;
  if (speaking) {
    g.strokeStyle = '#3ddc84';
    g.lineWidth = 4;
    g.stroke();
  }
  if (mark) {
    g.fillStyle = muted ? '#e0524a' : '#3ddc84';
    g.beginPath();
    g.arc(26, canvas.height / 2, 9, 0, Math.PI * 2);
    g.fill();
    if (muted) {
      g.strokeStyle = '#fff';
      g.lineWidth = 3;
      g.beginPath();
      g.moveTo(20, canvas.height / 2 - 6);
      g.lineTo(32, canvas.height / 2 + 6);
      g.stroke();
    }
  }
  g.font = '600 30px system-ui, sans-serif';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  g.fillStyle = '#fff';
  let label = text;
  const room = canvas.width - 24 - (mark ? 40 : 0);
  while (g.measureText(label).width > room && label.length > 1) label = label.slice(0, -2) + '…';
  g.fillText(label, canvas.width / 2 + (mark ? 14 : 0), canvas.height / 2 + 1);
  texture.needsUpdate = true;
}

const _v = new THREE.Vector3();
// Keeps the plate 25 cm above the head node (or above the root when there is none).
export function placeNameplate(sprite, avatar) {
  const head = avatar.slot.head;
  if (head) head.getWorldPosition(_v);
  else avatar.root.getWorldPosition(_v).y += 1.7;
  sprite.position.set(_v.x, _v.y + 0.28, _v.z);
}
