// The microphone's samples, taken on the audio thread (voice-capture.js): 20 ms blocks of the
// first input channel, posted with the context frame of their first sample. On the audio thread
// because a page's main thread can be busy for longer than a capture queue holds (a slow frame):
// a MediaStreamTrackProcessor read there drops audio; these messages wait instead.
const BLOCK = 960;  // 20 ms at 48 kHz, the Opus frame

class VoiceCaptureProcessor extends AudioWorkletProcessor {
  constructor() {
    super();
    this.on = false;
    this.block = new Float32Array(BLOCK);
    this.fill = 0;
    this.start = 0;
    this.port.onmessage = (e) => {
      this.on = !!e.data.on;
      this.fill = 0;
    };
  }

  process(inputs) {
    const ch = inputs[0]?.[0];
    if (!this.on || !ch) return true;
    for (let i = 0; i < ch.length; i++) {
      if (this.fill === 0) this.start = currentFrame + i;
      this.block[this.fill++] = ch[i];
      if (this.fill === BLOCK) {
        this.port.postMessage({ frame: this.start, pcm: this.block }, [this.block.buffer]);
        this.block = new Float32Array(BLOCK);
        this.fill = 0;
      }
    }
    return true;
  }
}

registerProcessor('embody-voice-capture', VoiceCaptureProcessor);
