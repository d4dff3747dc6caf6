// The others' voices, each from where its avatar is: per speaker a WebCodecs AudioDecoder (Opus,
// in voice-decoder-worker.js), a playout schedule (voice-jitter.js) and source -> gain (the
// listener's own mute) -> HRTF PannerNode, all into one master gain; the AudioContext's listener follows the local head. The
// master is also split into left and right for level meters (what a test, or a person debugging,
// hears). Knows nothing of the connection or the avatars: it gets records and positions.
import * as THREE from 'three';
import { VoiceJitter, FRAME_SECONDS } from './voice-jitter.js';
import { decoderConfig } from './voice-capture.js';

const SPEAKING_RMS = 0.01;       // a decoded level above this is "speaking" on the nameplate...
const SPEAKING_HOLD_S = 0.3;     // ...until this long after the last such packet
const METER_TAU_S = 0.4;         // the output meters' smoothing
const LATENCY_SAMPLES = 2000;
const FRAME_US = Math.round(FRAME_SECONDS * 1e6);

export class VoicePlayback {
  constructor() {
    this.ctx = new AudioContext({ latencyHint: 'interactive' });
    this.master = this.ctx.createGain();
    this.master.connect(this.ctx.destination);
    const split = this.ctx.createChannelSplitter(2);
    this.master.connect(split);
    this.meters = [0, 1].map((ch) => {
      const a = this.ctx.createAnalyser();
      a.fftSize = 2048;
      split.connect(a, ch);
      return a;
    });
    this.meterBuf = new Float32Array(2048);
    this.output = { left: 0, right: 0 };
    this.peers = new Map();  // speaker id -> state (see peer())
    this.latency = [];       // ms, capture on the speaker to heard here, the last LATENCY_SAMPLES packets
    this.transit = [];       // ms, capture on the speaker to its snapshot's arrival here, as many
    this.lastUpdate = 0;
    this.worker = new Worker(new URL('./voice-decoder-worker.js', import.meta.url));
    this.worker.postMessage({ config: decoderConfig() });
    this.worker.onmessage = ({ data: m }) => {
      const p = this.peers.get(m.speaker);
      if (p) this.play(p, m);
    };
    this.batch = [];
  }

  get running() {
    return this.ctx.state === 'running';
  }

  // Browsers start an AudioContext made without a user gesture suspended: the page calls this
  // from its first click or key press.
  resume() {
    if (this.ctx.state === 'suspended') this.ctx.resume().catch(() => {});
  }

  peer(id) {
    let p = this.peers.get(id);
    if (!p) {
      const gain = this.ctx.createGain();
      const panner = new PannerNode(this.ctx, {
        panningModel: 'HRTF', distanceModel: 'inverse', refDistance: 1, maxDistance: 40, rolloffFactor: 1.2,
      });
      gain.connect(panner).connect(this.master);
      p = {
        id, gain, panner, jitter: new VoiceJitter(), pending: [], chunkCount: 0,
        received: 0, played: 0, muted: false,
        playing: [],       // {at, end, rms} of the scheduled packets, in time order
        level: 0, speakingUntil: 0,
      };
      this.peers.set(id, p);
    }
    return p;
  }

  // The voice records of one snapshot ([{speaker, seq, capture_ms, data}], PROTOCOL.md 4.5).
  // Each goes to the decoder at once and is scheduled when its audio comes back: the decoder's
  // turnaround (and however long this page's main thread is busy, a slow frame on a slow
  // machine) is part of the transit the jitter buffer measures.
  receive(records) {
    const now = Date.now();
    for (const r of records) {
      const p = this.peer(r.speaker);
      p.received++;
      this.transit.push(now - unwrapMs(r.capture_ms));
      if (this.transit.length > LATENCY_SAMPLES) this.transit.shift();
      // Muted, or no clock to schedule on (a suspended context): not decoded at all.
      if (p.muted || !this.running) continue;
      // The chunk's timestamp only pairs the decoder's output with this packet.
      const ts = (p.chunkCount++) * FRAME_US;
      p.pending.push({ ts, seq: r.seq, capture_ms: r.capture_ms });
      this.batch.push({ speaker: r.speaker, ts, data: r.data });
    }
    if (this.batch.length) {
      this.worker.postMessage({ decode: this.batch }, this.batch.map((r) => r.data.buffer));
      this.batch = [];
    }
  }

  // A decoded packet from the worker: {ts, rate, pcm}.
  play(p, { ts, rate, pcm }) {
    // Outputs come in decode order, their timestamps off by a microsecond now and then (the
    // decoder counts in samples): the oldest pending packet near the output's timestamp is its
    // (older ones the decoder lost).
    while (p.pending.length && p.pending[0].ts < ts - FRAME_US / 4) p.pending.shift();
    const rec = p.pending.length && p.pending[0].ts <= ts + FRAME_US / 4 ? p.pending.shift() : null;
    const at = rec && !p.muted ? p.jitter.schedule(rec.seq, rec.capture_ms, this.ctx.currentTime) : null;
    if (at === null) return;
    const n = pcm.length;
    const buffer = this.ctx.createBuffer(1, n, rate);
    buffer.copyToChannel(pcm, 0);
    let e = 0;
    for (let i = 0; i < n; i++) e += pcm[i] * pcm[i];
    const src = new AudioBufferSourceNode(this.ctx, { buffer });
    src.connect(p.gain);
    src.start(at);
    p.played++;
    p.playing.push({ at, end: at + n / rate, rms: Math.sqrt(e / n) });
    this.latency.push(this.heardAt(at) - unwrapMs(rec.capture_ms));
    if (this.latency.length > LATENCY_SAMPLES) this.latency.shift();
  }

  // Date.now() of the moment the context time `t` leaves the speakers: getOutputTimestamp pairs a
  // context time with the performance.now() at which it is heard (output latency included).
  heardAt(t) {
    const ts = this.ctx.getOutputTimestamp?.();
    const nowPerf = performance.now();
    if (ts && ts.performanceTime > 0) return Date.now() + (ts.performanceTime - nowPerf) + (t - ts.contextTime) * 1000;
    return Date.now() + (t - this.ctx.currentTime + (this.ctx.outputLatency || this.ctx.baseLatency || 0)) * 1000;
  }

  setMuted(id, on) {
    const p = this.peer(id);
    p.muted = !!on;
    // Already scheduled audio is cut at once: the gain, not only the packets to come.
    p.gain.gain.value = p.muted ? 0 : 1;
    if (p.muted) {
      p.playing.length = 0;
      p.level = 0;
    }
  }

  remove(id) {
    const p = this.peers.get(id);
    if (!p) return;
    this.worker.postMessage({ close: id });
    p.gain.disconnect();
    p.panner.disconnect();
    this.peers.delete(id);
  }

  // Every frame: the listener at the local head (an Object3D: the camera, whose world pose is the
  // head's in VR too), each speaker's panner at its head (heads: id -> THREE.Vector3, world), the
  // levels of what plays now and the output meters.
  update(head, heads) {
    const ctx = this.ctx;
    const now = ctx.currentTime;
    head.getWorldPosition(_p);
    head.getWorldQuaternion(_q);
    _f.set(0, 0, -1).applyQuaternion(_q);
    _u.set(0, 1, 0).applyQuaternion(_q);
    setListener(ctx.listener, _p, _f, _u);
    for (const p of this.peers.values()) {
      const at = heads.get(p.id);
      if (at) {
        p.panner.positionX.value = at.x;
        p.panner.positionY.value = at.y;
        p.panner.positionZ.value = at.z;
      }
      while (p.playing.length && p.playing[0].end <= now) p.playing.shift();
      const cur = p.playing[0];
      p.level = cur && cur.at <= now ? cur.rms : 0;
      if (p.level > SPEAKING_RMS) p.speakingUntil = now + SPEAKING_HOLD_S;
    }
    const dt = Math.min(0.25, Math.max(0, now - this.lastUpdate));
    this.lastUpdate = now;
    const k = 1 - Math.exp(-dt / METER_TAU_S);
    this.output.left += (this.meterRms(0) - this.output.left) * k;
    this.output.right += (this.meterRms(1) - this.output.right) * k;
  }

  meterRms(ch) {
    this.meters[ch].getFloatTimeDomainData(this.meterBuf);
    let e = 0;
    for (const x of this.meterBuf) e += x * x;
    return Math.sqrt(e / this.meterBuf.length);
  }

  levelOf(id) {
    return this.peers.get(id)?.level ?? 0;
  }

  speaking(id) {
    const p = this.peers.get(id);
    return !!p && !p.muted && p.speakingUntil > this.ctx.currentTime;
  }

  close() {
    for (const id of [...this.peers.keys()]) this.remove(id);
    this.worker.terminate();
    this.ctx.close().catch(() => {});
  }
}

// capture_ms is the low 32 bits of the speaker's Date.now(): the full value nearest to ours.
function unwrapMs(captureMs) {
  const now = Date.now();
  return now + ((captureMs - now) | 0);
}

function setListener(l, p, f, u) {
  if (l.positionX) {
    l.positionX.value = p.x;
    l.positionY.value = p.y;
    l.positionZ.value = p.z;
    l.forwardX.value = f.x;
    l.forwardY.value = f.y;
    l.forwardZ.value = f.z;
    l.upX.value = u.x;
    l.upY.value = u.y;
    l.upZ.value = u.z;
  } else {
    // Firefox: the older setters only.
    l.setPosition(p.x, p.y, p.z);
    l.setOrientation(f.x, f.y, f.z, u.x, u.y, u.z);
  }
}

const _p = new THREE.Vector3();
const _q = new THREE.Quaternion();
const _f = new THREE.Vector3();
const _u = new THREE.Vector3();
