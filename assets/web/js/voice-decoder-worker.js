// The voice decoders (voice-playback.js), one WebCodecs AudioDecoder per speaker, in a worker:
// on the page's main thread Chromium decodes about one packet per event-loop turn, which a busy
// page (a slow frame) turns into fewer packets a second than a speaker sends.
//   in:  {config}                                  the AudioDecoder configuration (first)
//        {decode: [{speaker, ts, data}]}           packets, in each speaker's order
//        {close: speaker}                          that speaker is gone
//   out: {speaker, ts, rate, pcm: Float32Array}    a decoded packet (its first channel)
let config = null;
const decoders = new Map();

function decoderOf(speaker) {
  let d = decoders.get(speaker);
  if (!d || d.state === 'closed') {
    d = new AudioDecoder({
      output: (audio) => {
        const pcm = new Float32Array(audio.numberOfFrames);
        audio.copyTo(pcm, { planeIndex: 0, format: 'f32-planar' });
        const msg = { speaker, ts: audio.timestamp, rate: audio.sampleRate, pcm };
        audio.close();
        postMessage(msg, [pcm.buffer]);
      },
      // A closed decoder is replaced at the next packet; the page skips what it never got.
      error: (e) => console.warn(`embody: voice decoder of ${speaker}`, e),
    });
    d.configure(config);
    decoders.set(speaker, d);
  }
  return d;
}

onmessage = ({ data: m }) => {
  if (m.config) config = m.config;
  for (const r of m.decode ?? []) {
    try {
      decoderOf(r.speaker).decode(new EncodedAudioChunk({ type: 'key', timestamp: r.ts, data: r.data }));
    } catch (e) {
      console.warn('embody: voice decode', e);
    }
  }
  if (m.close !== undefined) {
    const d = decoders.get(m.close);
    if (d && d.state !== 'closed') d.close();
    decoders.delete(m.close);
  }
};
