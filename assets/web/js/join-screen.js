// The join screen: name, room, an avatar from the catalog with a turning preview.
import * as THREE from 'three';

export class JoinScreen {
  constructor({ form, library, defaults, onJoin }) {
    this.form = form;
    this.library = library;
    this.onJoin = onJoin;
    this.name = form.querySelector('#join-name');
    this.room = form.querySelector('#join-room');
    this.avatar = form.querySelector('#join-avatar');
    this.license = form.querySelector('#join-license');
    this.messageEl = form.querySelector('#join-message');
    this.canvas = form.querySelector('#preview');
    for (const info of library.catalog.values()) {
      const o = document.createElement('option');
      o.value = info.id;
      o.textContent = info.name || info.id;
      this.avatar.append(o);
    }
    this.name.value = defaults.name ?? '';
    this.room.value = defaults.room ?? 'lobby';
    if (defaults.avatar && library.catalog.has(defaults.avatar)) this.avatar.value = defaults.avatar;
    this.avatar.addEventListener('change', () => this.preview(this.avatar.value));
    form.addEventListener('submit', (e) => {
      e.preventDefault();
      const name = this.name.value.trim();
      const room = this.room.value.trim();
      if (!name) return this.message('Please enter a name.');
      if (!/^[A-Za-z0-9._-]{1,64}$/.test(room)) return this.message('Room names are 1-64 letters, digits, dots, dashes or underscores.');
      if (new TextEncoder().encode(name).length > 64) return this.message('That name is too long (at most 64 bytes).');
      this.onJoin({ name, room, avatar: this.avatar.value });
    });
    this.renderer = null;
    this.current = null;
  }

  show(message = '') {
    this.form.hidden = false;
    this.message(message);
    this.startPreview();
    this.preview(this.avatar.value);
    (this.name.value ? this.room : this.name).focus();
  }

  hide() {
    this.form.hidden = true;
    this.stopPreview();
  }

  message(text) {
    this.messageEl.textContent = text;
  }

  startPreview() {
    if (this.renderer) return;
    const renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: true, alpha: true });
    renderer.setPixelRatio(Math.min(devicePixelRatio, 2));
    renderer.setSize(this.canvas.clientWidth || 180, this.canvas.clientHeight || 220, false);
    renderer.outputColorSpace = THREE.SRGBColorSpace;
    const scene = new THREE.Scene();
    scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.0));
    const light = new THREE.DirectionalLight(0xffffff, 1.5);
    light.position.set(1, 3, 2);
    scene.add(light);
    const camera = new THREE.PerspectiveCamera(35, 180 / 220, 0.1, 20);
    camera.position.set(0, 0.95, 3.4);
    camera.lookAt(0, 0.85, 0);
    this.scene = scene;
    this.camera = camera;
    this.renderer = renderer;
    renderer.setAnimationLoop((t) => {
      if (this.current) this.current.root.rotation.y = t * 0.0006;
      renderer.render(scene, camera);
    });
  }

  stopPreview() {
    if (!this.renderer) return;
    this.renderer.setAnimationLoop(null);
    this.renderer.dispose();
    this.renderer = null;
    this.current = null;
  }

  async preview(id) {
    const info = this.library.info(id);
    this.license.textContent = info ? `${info.id} · ${info.license ?? 'licence unknown'} · ${(info.height ?? 0).toFixed(2)} m` : '';
    try {
      const avatar = await this.library.instantiate(id);
      if (!this.renderer || this.avatar.value !== id) return;
      if (this.current) this.current.dispose();
      // Normalise to 1.75 m so that every model fills the preview the same way.
      avatar.root.scale.setScalar(1.75 / (info.height || 1.75));
      this.scene.add(avatar.root);
      this.current = avatar;
    } catch (e) {
      this.message(`Could not load ${id}: ${e.message}`);
    }
  }
}
