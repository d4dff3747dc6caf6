// The playout schedule of one speaker's voice packets (a jitter buffer without the buffer: the
// Web Audio clock holds the decoded audio, this decides when each packet starts). Pure: no DOM,
// no Web Audio, so that node can test it alone.
//
// Packets reach a listener bundled in 72 Hz snapshots, so they come in bursts even on a perfect
// link; each is played `delay` seconds after the moment it would have arrived with the smallest
// transit seen lately. The delay follows the spread of the transits (the jitter) within
// [minDelay, maxDelay]. Within a talkspurt the packets play back to back (seq after seq, 20 ms
// each, a lost packet's slot left silent); the delay changes only where a new talkspurt starts
// (a silence the speaker did not send) or a packet came too late for its slot, so that it never
// makes a click in the middle of a word.

export const FRAME_SECONDS = 0.02;

export class VoiceJitter {
  // minDelay, maxDelay: the delay's range (s); margin: the jitter's headroom (s); window: how
  // many recent packets the transit statistics cover; lead: how far ahead of `now` a packet has
  // to start at the earliest (the decoder and the audio thread's own latency).
  constructor({ minDelay = 0.04, maxDelay = 0.12, margin = 0.015, window = 100, lead = 0.01 } = {}) {
    Object.assign(this, { minDelay, maxDelay, margin, windowSize: window, lead });
    this.transits = [];      // (arrival - capture time) of the last `window` packets, s
    this.delay = minDelay;   // the current target delay, s
    this.lastSeq = null;     // the last seq taken (u16)
    this.lastCaptureMs = 0;  // its capture_ms, and that unwrapped in s
    this.lastCapture = 0;
    this.slotSeq = null;     // seq and start time of the slot the current talkspurt counts from
    this.slotTime = 0;
    this.late = 0;           // packets that missed their slot (and re-anchored the talkspurt)
    this.dropped = 0;        // packets refused: duplicates, older than the last, or overflow
  }

  // A packet arrived at `arrival` (s, the playout clock) with its u16 seq and u32 capture_ms.
  // -> the playout-clock time at which it starts, or null when it is not to be played.
  schedule(seq, captureMs, arrival) {
    // 1. Order: a seq at or before the last one is a duplicate or too old to place.
    const first = this.lastSeq === null;
    const ds = first ? 0 : ((seq - this.lastSeq) << 16) >> 16;  // signed u16 difference
    if (!first && ds <= 0) {
      this.dropped++;
      return null;
    }
    // capture_ms wraps at 2^32 ms (49 days): unwrapped against the last one.
    const capture = first ? captureMs / 1000 : this.lastCapture + ((captureMs - this.lastCaptureMs) | 0) / 1000;
    const gap = first ? Infinity : capture - this.lastCapture;
    this.lastSeq = seq;
    this.lastCaptureMs = captureMs >>> 0;
    this.lastCapture = capture;

    // 2. Statistics: the smallest transit lately and the spread above it set the target delay.
    const transit = arrival - capture;
    this.transits.push(transit);
    if (this.transits.length > this.windowSize) this.transits.shift();
    let min = Infinity;
    let max = -Infinity;
    for (const t of this.transits) {
      if (t < min) min = t;
      if (t > max) max = t;
    }
    const target = Math.min(this.maxDelay, Math.max(this.minDelay, max - min + this.margin));

    // 3. Within a talkspurt (the capture times advance by the frames the seqs say, give or take
    // rounding to the millisecond): back to back after the slot.
    const continues = !first && Math.abs(gap - ds * FRAME_SECONDS) < 0.01 + 0.002 * ds;
    if (continues && this.slotSeq !== null) {
      const at = this.slotTime + (((seq - this.slotSeq) << 16) >> 16) * FRAME_SECONDS;
      if (at >= arrival + this.lead) {
        // Too much queued (the delay was raised by a burst long gone): leave this packet out,
        // which shortens the queue by one frame.
        if (at - arrival > target + 3 * FRAME_SECONDS) {
          this.slotTime -= FRAME_SECONDS;
          this.dropped++;
          return null;
        }
        return at;
      }
      this.late++;
    }
    // 4. A new talkspurt, or a packet too late for its slot: anchor here with the current target.
    this.delay = target;
    const at = Math.max(capture + min + target, arrival + this.lead);
    this.slotSeq = seq;
    this.slotTime = at;
    return at;
  }
}
