// The microphone as voice packets (PROTOCOL.md 4.5): getUserMedia with echo cancellation and noise
// suppression -> a 48 kHz AudioContext whose worklet (voice-capture-worklet.js) hands over 20 ms
// blocks -> WebCodecs AudioEncoder, Opus mono, 20 ms frames, 24 kb/s -> onPacket({seq,
// capture_ms, data}). Knows nothing of the connection or the page.
import { VOICE_CODEC, MAX_VOICE_PAYLOAD } from 'embody-protocol';

const GATE_RMS = 0.003;        // about -50 dBFS: below it (after noise suppression) nobody talks
const HANGOVER_US = 300000;    // keep sending this long after the last loud block: word endings

// What this browser can do: capture (microphone + Opus encoder) and playback (Opus decoder).
// Synchronous, by what exists; voiceSupportChecked() asks the codecs themselves.
export function voiceSupport() {
  const playback = typeof AudioDecoder === 'function' && typeof AudioContext === 'function';
  const capture = playback && typeof AudioEncoder === 'function' && typeof AudioWorkletNode === 'function'
    && !!navigator.mediaDevices?.getUserMedia;
  const why = !playback ? 'this browser has no WebCodecs audio decoder'
    : !capture ? 'this browser cannot encode the microphone (no WebCodecs AudioEncoder or AudioWorklet)' : null;
  return { playback, capture, why };
}

export function encoderConfig(sampleRate = VOICE_CODEC.sampleRate) {
  return {
    codec: VOICE_CODEC.codec, sampleRate, numberOfChannels: 1, bitrate: VOICE_CODEC.bitrate,
    opus: { frameDuration: VOICE_CODEC.frameMs * 1000 },
  };
}

export function decoderConfig() {
  return { codec: VOICE_CODEC.codec, sampleRate: VOICE_CODEC.sampleRate, numberOfChannels: 1 };
}

// voiceSupport(), then whether the codecs take Opus: -> {playback, capture, why}.
export async function voiceSupportChecked() {
  const s = voiceSupport();
  try {
    if (s.playback && !(await AudioDecoder.isConfigSupported(decoderConfig())).supported) {
      return { playback: false, capture: false, why: 'this browser cannot decode Opus' };
    }
    if (s.capture && !(await AudioEncoder.isConfigSupported(encoderConfig())).supported) {
      return { ...s, capture: false, why: 'this browser cannot encode Opus' };
    }
  } catch (e) {
    return { playback: false, capture: false, why: `the audio codecs failed (${e.message})` };
  }
  return s;
}

export class VoiceCapture extends EventTarget {
  // onPacket({seq, capture_ms, data: Uint8Array}): one Opus packet to send (false: not sent).
  constructor({ onPacket }) {
    super();
    this.onPacket = onPacket;
    this.stream = null;
    this.ctx = null;
    this.node = null;
    this.opening = null;
    this.transmitting = false;
    this.encoder = null;
    this.seq = 0;
    this.sent = 0;
    this.level = 0;               // RMS of the last block, 0..1
    this.lastLoudUs = -Infinity;  // timestamp of the last block above the gate
    this.offsetMs = Infinity;     // Date.now() minus the capture context's clock (see take())
    this.error = null;
    this.blocks = 0;              // blocks taken, and the capture time lost between them
    this.lostUs = 0;
    this.nextFrame = null;
  }

  get track() {
    return this.stream?.getAudioTracks()[0] ?? null;
  }

  get open() {
    return this.track?.readyState === 'live' && !!this.node;
  }

  // Asks for the microphone once (the browser's prompt); resolves when the capture runs, rejects
  // with the browser's reason (NotAllowedError, NotFoundError, ...).
  start() {
    if (this.open) return Promise.resolve();
    if (!this.opening) {
      this.opening = this.openTrack().catch((e) => {
        this.stop();
        throw e;
      }).finally(() => { this.opening = null; });
    }
    return this.opening;
  }

  async openTrack() {
    this.stream = await navigator.mediaDevices.getUserMedia({
      audio: { echoCancellation: true, noiseSuppression: true, autoGainControl: true, channelCount: 1 },
    });
    this.track.addEventListener('ended', () => this.dispatchEvent(new Event('ended')));
    // A context of its own at the codec's rate (the browser resamples the device to it).
    this.ctx = new AudioContext({ sampleRate: VOICE_CODEC.sampleRate, latencyHint: 'interactive' });
    await this.ctx.audioWorklet.addModule(new URL('./voice-capture-worklet.js', import.meta.url));
    const source = this.ctx.createMediaStreamSource(this.stream);
    const node = new AudioWorkletNode(this.ctx, 'embody-voice-capture', { numberOfInputs: 1, numberOfOutputs: 1, outputChannelCount: [1] });
    node.port.onmessage = (e) => this.take(e.data.frame, e.data.pcm);
    // Pulled by the destination (a node nobody listens to may not run); its output is silence.
    source.connect(node).connect(this.ctx.destination);
    this.node = node;
    this.error = null;
    if (this.ctx.state === 'suspended') await this.ctx.resume();
    this.setTransmitting(this.transmitting);
  }

  // Starts or stops sending; the microphone stays open (so that push-to-talk starts at once) but
  // its track is disabled while not sending, so that the browser shows it as paused.
  setTransmitting(on) {
    this.transmitting = !!on;
    if (this.track) this.track.enabled = this.transmitting;
    this.node?.port.postMessage({ on: this.transmitting });
    this.nextFrame = null;
    if (!this.transmitting) this.closeEncoder();
  }

  // One 20 ms block from the worklet: frame is the context frame of its first sample.
  take(frame, pcm) {
    if (!this.transmitting) return;
    const rate = this.ctx.sampleRate;
    // The capture clock: the context's time runs with the audio device, which hands each block
    // over at the earliest when its last sample is in; so the smallest Date.now() - currentTime
    // seen maps context frames to Date.now(). It may grow 1 ms a second, to follow a wall clock
    // that jumps, without trusting one late message.
    this.offsetMs = Math.min(this.offsetMs + pcm.length / rate, Date.now() - this.ctx.currentTime * 1000);
    if (this.nextFrame !== null && frame > this.nextFrame) this.lostUs += ((frame - this.nextFrame) / rate) * 1e6;
    this.nextFrame = frame + pcm.length;
    this.blocks++;
    let e = 0;
    for (let i = 0; i < pcm.length; i++) e += pcm[i] * pcm[i];
    this.level = Math.sqrt(e / pcm.length);
    const timestamp = Math.round((frame / rate) * 1e6);
    if (this.level > GATE_RMS) this.lastLoudUs = timestamp;
    const data = new AudioData({ format: 'f32-planar', sampleRate: rate, numberOfFrames: pcm.length, numberOfChannels: 1, timestamp, data: pcm });
    try {
      this.ensureEncoder().encode(data);
    } catch (err) {
      this.fail(err);
    }
    data.close();
  }

  // The encoder, made when sending starts (and after an error).
  ensureEncoder() {
    if (this.encoder && this.encoder.state !== 'closed') return this.encoder;
    this.encoder = new AudioEncoder({ output: (chunk) => this.output(chunk), error: (err) => this.fail(err) });
    this.encoder.configure(encoderConfig(this.ctx.sampleRate));
    return this.encoder;
  }

  closeEncoder() {
    if (this.encoder && this.encoder.state !== 'closed') this.encoder.close();
    this.encoder = null;
  }

  output(chunk) {
    // Silence is not sent (PROTOCOL.md 4.5: a silent client sends nothing): a packet goes when a
    // block within the hangover before it, or in it, was above the gate.
    if (!this.transmitting || chunk.timestamp > this.lastLoudUs + HANGOVER_US) return;
    if (chunk.byteLength < 1 || chunk.byteLength > MAX_VOICE_PAYLOAD) return;
    const data = new Uint8Array(chunk.byteLength);
    chunk.copyTo(data);
    this.seq = (this.seq + 1) & 0xffff;
    const capture_ms = Math.floor(chunk.timestamp / 1000 + this.offsetMs) >>> 0;
    if (this.onPacket({ seq: this.seq, capture_ms, data }) !== false) this.sent++;
  }

  fail(err) {
    this.error = err?.message ?? String(err);
    console.warn('embody: voice capture', err);
    this.closeEncoder();
  }

  // Closes the microphone (Leave).
  stop() {
    this.setTransmitting(false);
    for (const t of this.stream?.getTracks() ?? []) t.stop();
    this.stream = null;
    this.node = null;
    this.ctx?.close().catch(() => {});
    this.ctx = null;
  }
}
