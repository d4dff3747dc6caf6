// The join screen: name, room, an avatar from the catalog with a turning preview, or one's own
// avatar uploaded from a file, previewed with the bones the server recognised and its report.
import * as THREE from 'three';
import { uploadAvatar, describeReport } from './avatar-upload.js';
import { BoneMarkers, MARKER_COLOURS } from './bone-markers.js';

export class JoinScreen {
  // token: the page's access token (?token=), which an upload needs on a server with --auth-secret.
  constructor({ form, library, defaults, onJoin, token = null }) {
    this.form = form;
    this.library = library;
    this.onJoin = onJoin;
    this.token = token;
    this.name = form.querySelector('#join-name');
    this.room = form.querySelector('#join-room');
    this.avatar = form.querySelector('#join-avatar');
    this.license = form.querySelector('#join-license');
    this.messageEl = form.querySelector('#join-message');
    this.canvas = form.querySelector('#preview');
    this.uploadButton = form.querySelector('#upload-button');
    this.fileInput = form.querySelector('#upload-file');
    this.reportEl = form.querySelector('#upload-report');
    for (const info of library.catalog.values()) this.addOption(info);
    library.addEventListener('added', (ev) => this.addOption(ev.detail));
    // The reports of this page's uploads by avatar id (the catalog does not keep them).
    this.reports = new Map();
    // For tests and for people debugging (window.embody.upload).
    this.upload = { status: 'idle', id: null, code: null, message: null, httpStatus: null, file: null, bytes: null,
      uploadMs: null, previewMs: null, markers: null, summary: null };
    this.uploadButton.addEventListener('click', () => this.fileInput.click());
    this.fileInput.addEventListener('change', () => {
      const file = this.fileInput.files?.[0];
      this.fileInput.value = '';  // the same file again is a new choice
      if (file) this.uploadFile(file);
    });
    this.name.value = defaults.name ?? '';
    this.room.value = defaults.room ?? 'lobby';
    // The server's default avatar (a person, not a test mannequin) unless the page asked for one.
    this.avatar.value = defaults.avatar && library.catalog.has(defaults.avatar) ? defaults.avatar : library.defaultId;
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
    this.markers = null;
    this.turning = true;
    this.facingYaw = 0;
  }

  addOption(info) {
    if ([...this.avatar.options].some((o) => o.value === info.id)) return;
    const o = document.createElement('option');
    o.value = info.id;
    o.textContent = info.uploaded ? `${info.name || info.id} (uploaded)` : info.name || info.id;
    this.avatar.append(o);
  }

  // Uploads a file chosen with "Use your own avatar"; on success the avatar joins the catalog, is
  // selected and previewed with its markers and report; a refusal shows the server's reason.
  async uploadFile(file) {
    this.upload = { ...this.upload, status: 'uploading', id: null, code: null, message: null, httpStatus: null,
      file: file.name, bytes: file.size, uploadMs: null, previewMs: null, markers: null, summary: null };
    this.message(`Uploading ${file.name} (${Math.ceil(file.size / 1024)} kB)...`);
    this.uploadButton.disabled = true;
    const r = await uploadAvatar(file, { token: this.token });
    this.uploadButton.disabled = false;
    this.upload.httpStatus = r.status;
    this.upload.uploadMs = Math.round(r.ms);
    if (!r.ok) {
      Object.assign(this.upload, { status: 'refused', code: r.code, message: r.message });
      this.message(`Not accepted: ${r.message} (${r.code})`);
      return;
    }
    const entry = r.entry;
    this.library.add(entry);
    const report = describeReport(entry);
    this.reports.set(entry.id, report);
    Object.assign(this.upload, { id: entry.id, summary: report.summary });
    this.message('');
    this.avatar.value = entry.id;
    const t0 = performance.now();
    const error = await this.preview(entry.id);
    if (this.upload.id !== entry.id) return;  // another upload came meanwhile
    this.upload.previewMs = Math.round(performance.now() - t0);
    // Accepted by the server but not drawable here (three.js refused the model): say so, as a
    // refusal of this browser's, so the user does not join in a body no one will see.
    if (error) Object.assign(this.upload, { status: 'refused', code: 'load_failed', message: error.message });
    else this.upload.status = 'ready';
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
      // Turning from facing the camera (the catalog's forward); held a little past it when a test
      // wants a still picture (window.embody.previewTurning = false).
      if (this.current) this.current.root.rotation.y = this.facingYaw + (this.turning ? t * 0.0006 : 0.45);
      this.markers?.update();
      renderer.render(scene, camera);
    });
  }

  stopPreview() {
    if (!this.renderer) return;
    this.renderer.setAnimationLoop(null);
    this.renderer.dispose();
    this.renderer = null;
    this.current = null;
    this.markers = null;
    this.turning = true;
    this.facingYaw = 0;
  }

  // -> null, or the error that kept the model from loading (shown in the message area).
  async preview(id) {
    const info = this.library.info(id);
    this.license.textContent = info ? `${info.id} · ${info.license ?? 'licence unknown'} · ${(info.height ?? 0).toFixed(2)} m` : '';
    this.showReport(this.reports.get(id) ?? null);
    try {
      const avatar = await this.library.instantiate(id);
      if (!this.renderer || this.avatar.value !== id) return;
      if (this.current) this.current.dispose();
      this.markers?.dispose();
      this.markers = null;
      // Normalise to 1.75 m so that every model fills the preview the same way.
      avatar.root.scale.setScalar(1.75 / (info.height || 1.75));
      const f = info.forward ?? [0, 0, 1];
      this.facingYaw = -Math.atan2(f[0], f[2]);  // the model's forward turned to +z, the camera
      this.scene.add(avatar.root);
      this.current = avatar;
      // An uploaded avatar shows what the server recognised; the bundled ones need no proof.
      if (info.uploaded) {
        this.markers = new BoneMarkers(avatar);
        this.markers.update();
        this.scene.add(this.markers.group);
        if (this.upload.id === id) this.upload.markers = { ...this.markers.counts };
      }
      return null;
    } catch (e) {
      this.message(`Could not load ${id}: ${e.message}`);
      return e;
    }
  }

  // The upload's report in words beside the preview (hidden for avatars this page did not upload).
  showReport(report) {
    const el = this.reportEl;
    this.form.classList.toggle('with-report', !!report);
    el.hidden = !report;
    el.replaceChildren();
    if (!report) return;
    const p = (text, cls) => {
      const e = document.createElement('p');
      if (cls) e.className = cls;
      if (text) e.textContent = text;
      el.append(e);
      return e;
    };
    const legend = p('', 'legend');
    for (const [side, colour] of Object.entries(MARKER_COLOURS)) {
      const dot = document.createElement('span');
      dot.className = 'dot';
      dot.style.background = `#${colour.toString(16).padStart(6, '0')}`;
      legend.append(dot, ` ${side} `);
    }
    p(report.summary, 'summary');
    const extra = [report.pose && `rest pose ${report.pose}`,
      report.facing !== null && `facing ${Math.round(report.facing * 100)} % sure`].filter(Boolean);
    if (extra.length) p(extra.join(' · '));
    const list = (title, items, none) => {
      if (!items.length) return p(`${title}: ${none}.`, 'heading');
      p(`${title} (${items.length}):`, 'heading');
      const ul = document.createElement('ul');
      for (const item of items) {
        const li = document.createElement('li');
        li.textContent = item;
        ul.append(li);
      }
      el.append(ul);
    };
    list('Not found', report.notFound, 'nothing');
    list('Warnings', report.warnings, 'none');
  }
}
