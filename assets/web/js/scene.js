// The room: renderer, camera rig, lights, floor and the wall mirror.
import * as THREE from 'three';
import { Reflector } from 'three/addons/objects/Reflector.js';

export const MIRROR_Z = -1.7;

// Software GL (SwiftShader, llvmpipe: machines without a GPU, headless test browsers) is slow:
// there the page renders fewer pixels, without antialiasing, and a smaller mirror image.
export function softwareRendering() {
  const forced = new URLSearchParams(location.search).get('quality');
  if (forced) return forced === 'low';
  try {
    const gl = document.createElement('canvas').getContext('webgl2');
    const info = gl && gl.getExtension('WEBGL_debug_renderer_info');
    const name = info ? gl.getParameter(info.UNMASKED_RENDERER_WEBGL) : '';
    gl?.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|software/i.test(name);
  } catch {
    return false;
  }
}

export function createWorld(canvas) {
  const low = softwareRendering();
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: !low, preserveDrawingBuffer: true });
  renderer.setPixelRatio(low ? 0.5 : Math.min(devicePixelRatio, 2));
  renderer.setSize(innerWidth, innerHeight, false);
  renderer.outputColorSpace = THREE.SRGBColorSpace;

  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x2b3140);
  scene.fog = new THREE.Fog(0x2b3140, 12, 30);

  // The camera lives in a rig: in VR the rig is where the tracking space stands in the room (three
  // puts the headset pose under the camera's parent); on the desktop the camera moves itself.
  const rig = new THREE.Group();
  rig.name = 'rig';
  const camera = new THREE.PerspectiveCamera(70, innerWidth / innerHeight, 0.05, 100);
  camera.position.set(0, 1.6, 0);
  rig.add(camera);
  scene.add(rig);

  scene.add(new THREE.HemisphereLight(0xdde6ff, 0x3a3228, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.8);
  sun.position.set(2, 5, 3);
  scene.add(sun);

  const floor = new THREE.Mesh(
    new THREE.CircleGeometry(12, 48).rotateX(-Math.PI / 2),
    low ? new THREE.MeshLambertMaterial({ color: 0x59606e }) : new THREE.MeshStandardMaterial({ color: 0x59606e, roughness: 0.95 }),
  );
  floor.name = 'floor';
  scene.add(floor);
  const grid = new THREE.GridHelper(24, 24, 0x7a8294, 0x6a7282);
  grid.position.y = 0.002;
  scene.add(grid);

  // The mirror: a wall in front of the spawn points, with a frame.
  const mirrorGroup = new THREE.Group();
  mirrorGroup.name = 'mirror';
  const mirror = new Reflector(new THREE.PlaneGeometry(5, 2.4), {
    textureWidth: low ? 384 : 1024,
    textureHeight: low ? 192 : 512,
    color: 0xd8dce4,
    multisample: low ? 0 : 4,
  });
  // 8-bit colour is plenty for a mirror and much cheaper than half floats in software GL.
  if (low) mirror.getRenderTarget().texture.type = THREE.UnsignedByteType;
  mirror.position.set(0, 1.25, MIRROR_Z);
  mirror.renderOrder = -1;  // drawn first: see main.js (own head shown in the mirror only)
  mirrorGroup.add(mirror);
  const frame = new THREE.Mesh(
    new THREE.BoxGeometry(5.2, 2.6, 0.06),
    new THREE.MeshLambertMaterial({ color: 0x2a2420 }),
  );
  frame.position.set(0, 1.25, MIRROR_Z - 0.04);
  mirrorGroup.add(frame);
  scene.add(mirrorGroup);

  function resize() {
    if (renderer.xr.isPresenting) return;
    camera.aspect = innerWidth / innerHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(innerWidth, innerHeight, false);
  }
  addEventListener('resize', resize);

  return { renderer, scene, camera, rig, mirror, mirrorGroup, resize, low };
}

// Software GL: a cheaper material with the same colour for every mesh of a model.
export function simplifyMaterials(object) {
  const cache = new Map();
  object.traverse((o) => {
    if (!o.isMesh) return;
    const swap = (m) => {
      if (!m || m.isMeshLambertMaterial) return m;
      if (!cache.has(m)) cache.set(m, new THREE.MeshLambertMaterial({ color: m.color, map: m.map ?? null, name: m.name }));
      return cache.get(m);
    };
    o.material = Array.isArray(o.material) ? o.material.map(swap) : swap(o.material);
  });
}

// Where the n-th user of a room starts: side by side in front of the mirror, turned a little
// toward each other, so that everyone sees the others and, in the mirror, themselves.
export function spawnPoint(n) {
  const row = Math.floor(n / 4);
  const k = n % 4;
  const x = [-0.75, 0.75, -2.0, 2.0][k];
  const z = 0.2 + row * 1.6;
  // face a point on the mirror's axis, a little in front of it
  const yaw = Math.atan2(x, z - (MIRROR_Z + 0.3)) ;
  return { x, z, yaw };
}
