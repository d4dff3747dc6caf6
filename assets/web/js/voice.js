// Spatial voice on the page (issue 18, PROTOCOL.md 4.5): the microphone button and push-to-talk,
// the per-peer mute list, the note when voice cannot work here, and the wiring of the capture
// (voice-capture.js) to the connection and of the snapshots' voice records to the playback
// (voice-playback.js). main.js hands it the connection, the records and the heads each frame.
import * as THREE from 'three';
import { VoiceCapture, voiceSupport, voiceSupportChecked } from './voice-capture.js';
import { VoicePlayback } from './voice-playback.js';

export class Voice {
  // elements: {button, note, list}; peers: () => Map<id, {id, name}> (the others in the room).
  constructor({ button, note, list, peers }) {
    this.el = { button, note, list };
    this.peersOf = peers;
    this.support = voiceSupport();
    this.connection = null;
    this.accepted = false;      // the server granted "voice" on this session
    this.micOn = false;         // the button's state (the microphone starts off)
    this.held = new Set();      // push-to-talk sources held: 'key', 'xr'
    this.muted = new Set();     // peers this listener muted
    this.playback = null;
    this.capture = this.support.capture ? new VoiceCapture({ onPacket: (f) => this.connection?.sendVoice(f) ?? false }) : null;
    this.capture?.addEventListener('ended', () => this.setMicrophone(false, 'the microphone was disconnected'));
    this.serverProblem = null;  // why voice is off on this server/session
    this.micProblem = null;     // why the microphone went off (refused, unplugged, forbidden)
    this.listed = '';
    voiceSupportChecked().then((s) => {
      if (s.capture === this.support.capture && s.playback === this.support.playback) return;
      this.support = s;
      if (!s.capture) {
        this.capture?.stop();
        this.capture = null;
      }
      this.render();
    });
    button.addEventListener('click', () => this.setMicrophone(!this.micOn));
    // Push-to-talk: hold T (not while typing in a field).
    addEventListener('keydown', (e) => {
      if (e.code === 'KeyT' && !e.repeat && !isTyping(e)) this.pushToTalk('key', true);
    });
    addEventListener('keyup', (e) => { if (e.code === 'KeyT') this.pushToTalk('key', false); });
    addEventListener('blur', () => this.pushToTalk('key', false));
    // Browsers keep an AudioContext silent until the page is clicked or a key pressed.
    const resume = () => this.playback?.resume();
    addEventListener('pointerdown', resume);
    addEventListener('keydown', resume);
    list.addEventListener('click', (e) => {
      const id = Number(e.target.closest('[data-peer]')?.dataset.peer);
      if (id) this.mute(id, !this.muted.has(id));
    });
    setInterval(() => this.render(), 300);
    this.render();
  }

  // Whether to ask for the extension: a page that cannot play voices does not take them.
  get wanted() {
    return this.support.playback;
  }

  // A new session's welcome (also after a reconnect).
  attach(connection) {
    this.connection = connection;
    this.accepted = connection.voiceAccepted;
    if (this.accepted && !this.playback) this.playback = new VoicePlayback();
    this.serverProblem = !this.accepted && this.support.playback ? 'this server has no voice' : null;
    this.apply();
  }

  // Leave: the microphone closes, the voices go.
  detach() {
    this.connection = null;
    this.accepted = false;
    this.micOn = false;
    this.held.clear();
    this.capture?.stop();
    for (const id of [...(this.playback?.peers.keys() ?? [])]) this.playback.remove(id);
    this.render();
  }

  get microphone() {
    return this.micOn;
  }

  // The button: the microphone on (asking the browser the first time) or off. why: a reason
  // shown when it went off by itself.
  setMicrophone(on, why = null) {
    this.micOn = !!on && !!this.capture;
    if (why) this.micProblem = why;
    else if (this.micOn) this.micProblem = null;
    this.apply();
  }

  pushToTalk(source, held) {
    if (held === this.held.has(source)) return;
    if (held) this.held.add(source);
    else this.held.delete(source);
    this.apply();
  }

  get transmitting() {
    return !!this.capture?.transmitting;
  }

  // Opens the microphone when someone wants to talk, and sends only while they do.
  apply() {
    const want = !!this.capture && this.accepted && (this.micOn || this.held.size > 0);
    if (want && !this.capture.open) {
      this.capture.start().then(() => this.apply(), (e) => {
        this.micOn = false;
        this.held.clear();
        this.micProblem = `no microphone (${e.name === 'NotAllowedError' ? 'not allowed' : e.message || e.name})`;
        this.render();
      });
    } else if (this.capture) {
      this.capture.setTransmitting(want);
    }
    this.render();
  }

  mute(id, on) {
    if (on) this.muted.add(id);
    else this.muted.delete(id);
    this.playback?.setMuted(id, on);
    this.render();
  }

  receive(records) {
    if (this.playback && records.length) this.playback.receive(records);
  }

  removePeer(id) {
    this.playback?.remove(id);
  }

  // Every frame: head is the local camera; users: the room's user records (main.js).
  update(head, users) {
    if (!this.playback) return;
    _heads.clear();
    for (const u of users.values()) {
      if (u.self || !u.instance?.root.visible) continue;
      const v = (_vs.get(u.id) ?? _vs.set(u.id, new THREE.Vector3()).get(u.id));
      if (!u.instance.worldOf('head', v)) u.instance.root.getWorldPosition(v).y += 1.6;
      _heads.set(u.id, v);
    }
    this.playback.update(head, _heads);
  }

  levelOf(id) {
    return this.playback?.levelOf(id) ?? 0;
  }

  speaking(id) {
    return !!this.playback?.speaking(id);
  }

  serverError(e) {
    if (e.code === 'voice_forbidden') this.setMicrophone(false, 'your access token does not allow speaking');
    else console.warn('embody:', e.code, e.message);
  }

  // The HUD: the button's label, the note and the list of peers to mute.
  render() {
    const { button, note, list } = this.el;
    const opening = !!this.capture?.opening;
    button.disabled = !this.capture || !this.accepted;
    button.textContent = opening ? 'Mic: ...' : `Mic: ${this.transmitting ? 'on' : 'off'}`;
    button.setAttribute('aria-pressed', String(this.micOn));
    const suspended = this.playback && this.playback.ctx.state === 'suspended';
    const problem = this.support.why ?? this.serverProblem ?? this.micProblem;
    const text = problem ? `Voice: ${problem}.`
      : suspended ? 'Click anywhere to hear the others.' : '';
    note.textContent = text;
    note.hidden = !text;
    const peers = this.accepted ? [...(this.peersOf()?.values() ?? [])] : [];
    const key = peers.map((p) => `${p.id}:${p.name}:${this.muted.has(p.id)}`).join('|');
    if (key === this.listed) return;
    this.listed = key;
    list.replaceChildren(...peers.map((p) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = 'secondary';
      b.dataset.peer = String(p.id);
      const muted = this.muted.has(p.id);
      b.textContent = `${muted ? 'Unmute' : 'Mute'} ${p.name}`;
      b.setAttribute('aria-pressed', String(muted));
      return b;
    }));
    list.hidden = peers.length === 0;
  }

  // For window.embody.audio: counts, levels and latencies (plain data).
  stats() {
    const pb = this.playback;
    const received = {};
    const played = {};
    const late = {};
    const dropped = {};
    const level = {};
    const speaking = {};
    const delayMs = {};
    for (const p of pb?.peers.values() ?? []) {
      received[p.id] = p.received;
      played[p.id] = p.played;
      late[p.id] = p.jitter.late;
      dropped[p.id] = p.jitter.dropped;
      level[p.id] = p.level;
      speaking[p.id] = pb.speaking(p.id);
      delayMs[p.id] = Math.round(p.jitter.delay * 1000);
    }
    return {
      supported: { capture: this.support.capture, playback: this.support.playback },
      enabled: this.accepted, note: this.el.note.hidden ? null : this.el.note.textContent,
      microphone: this.micOn, transmitting: this.transmitting, sent: this.capture?.sent ?? 0,
      micLevel: this.capture?.level ?? 0, micBlocks: this.capture?.blocks ?? 0, micLostMs: Math.round((this.capture?.lostUs ?? 0) / 1000), micError: this.capture?.error ?? null,
      context: pb?.ctx.state ?? null,
      received, played, late, dropped, level, speaking, delayMs, muted: [...this.muted],
      output: pb ? { ...pb.output } : { left: 0, right: 0 },
      latency: pb ? [...pb.latency] : [],
      transit: pb ? [...pb.transit] : [],
    };
  }
}

function isTyping(e) {
  return e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement || e.target instanceof HTMLTextAreaElement;
}

const _heads = new Map();
const _vs = new Map();
