// Name tags that float above each avatar's head and always face the viewer (sprites).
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
  sprite.userData.setText = (t) => draw(canvas, texture, t);
  sprite.userData.setText(text);
  return sprite;
}

function draw(canvas, texture, text) {
  const g = canvas.getContext('2d');
  g.clearRect(0, 0, canvas.width, canvas.height);
  g.fillStyle = 'rgba(10, 12, 20, 0.7)';
  const r = 18;
  g.beginPath();
  g.roundRect(2, 6, canvas.width - 4, canvas.height - 12, r);
  g.fill();
  g.font = '600 30px system-ui, sans-serif';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  g.fillStyle = '#fff';
  let label = text;
  while (g.measureText(label).width > canvas.width - 24 && label.length > 1) label = label.slice(0, -2) + '…';
  g.fillText(label, canvas.width / 2, canvas.height / 2 + 1);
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
