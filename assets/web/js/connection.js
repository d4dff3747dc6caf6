// One WebSocket session with the server: hello, control messages, snapshots, and reconnect with
// backoff. Knows the protocol (through the shared codec), nothing about rendering.
import {
  hello, ping, bye, setAvatar as setAvatarMessage, calibrate as calibrateMessage, encodePose, encodeVoice, decodeSnapshot,
  parseServerMessage, frameKind, FRAME_KIND, ERRORS, FEATURES,
} from 'embody-protocol';

// Refusals a retry cannot fix: the user has to change something (or the server's setup).
const GIVE_UP_CODES = new Set([
  'protocol_version', 'token_missing', 'token_malformed', 'token_bad_signature', 'token_alg_none',
  'token_expired', 'origin_forbidden', 'name_too_long', 'bad_room_name', 'bad_field', 'unknown_avatar',
  'room_full', 'too_many_rooms', 'room_forbidden', 'unknown_room', 'hello_required', 'bad_frame_kind',
  'bad_frame_size',
]);
const GIVE_UP_CLOSE = new Set([4401, 4403, 4426, 1002, 1003]);

const HUMAN = {
  room_full: 'This room is full. Try another room name.',
  too_many_rooms: 'The server has too many rooms open right now. Join an existing room or try later.',
  room_creation_rate: 'Too many new rooms from your network just now. Join an existing room or try again in a minute.',
  protocol_version: 'This page speaks a protocol version the server does not: reload the page.',
  token_missing: 'This server needs an access token (none given).',
  token_malformed: 'The access token is not valid.',
  token_bad_signature: 'The access token was not accepted (bad signature).',
  token_alg_none: 'The access token was not accepted (unsigned).',
  token_expired: 'The access token has expired.',
  room_forbidden: 'Your access token does not allow this room.',
  origin_forbidden: 'The server does not accept connections from this page\'s address.',
  unknown_avatar: 'The server does not know that avatar.',
  bad_room_name: 'Room names are 1-64 letters, digits, dots, dashes or underscores.',
  name_too_long: 'That name is too long (at most 64 bytes).',
  too_many_connections: 'The server is busy (too many connections); retrying.',
  server_shutdown: 'The server is restarting; reconnecting.',
  unknown_room: 'That room does not exist on this server.',
  voice_forbidden: 'Your access token does not allow speaking in this room.',
};

export function describeError(code, message) {
  return HUMAN[code] ? `${HUMAN[code]} (${code})` : `${message || code} (${code})`;
}

export class Connection extends EventTarget {
  // options: {url, name, room, avatar, token?, height?, voice?} (voice: ask for the "voice"
  // extension, when this page can play voices back)
  constructor(options) {
    super();
    this.options = { ...options };
    this.url = options.url;
    this.baseUrl = options.url;  // a redirect is followed once; retries start from here again
    this.ws = null;
    this.state = 'idle';          // idle | connecting | connected | error | closed
    this.welcome = null;
    this.attempt = 0;
    this.retryTimer = null;
    this.pingTimer = null;
    this.stopped = false;
    this.lastError = null;
    this.rttMs = null;
    this.calibration = null;      // the last calibrate sent: {height, arm_span}
    this.poseBuffer = new Uint8Array(96);
    this.poseHandsBuffer = new Uint8Array(128);  // a frame with the hands block (encodePose sends it whole)
  }

  start() {
    this.stopped = false;
    this.connect();
  }

  setState(state, detail = {}) {
    this.state = state;
    this.dispatchEvent(new CustomEvent('state', { detail: { state, ...detail } }));
  }

  connect() {
    clearTimeout(this.retryTimer);
    this.retryTimer = null;
    this.welcome = null;
    this.setState('connecting', { attempt: this.attempt });
    let ws;
    try {
      ws = new WebSocket(this.url);
    } catch (e) {
      this.fail('bad_url', `cannot open ${this.url}: ${e.message}`, true);
      return;
    }
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    ws.onopen = () => {
      const { name, room, avatar, token, height } = this.options;
      const { voice } = this.options;
      const features = voice ? [FEATURES.HANDS, FEATURES.VOICE] : [FEATURES.HANDS];
      ws.send(hello({ name, room, avatar: avatar ?? '', token, height, features }));
    };
    ws.onmessage = (ev) => this.onMessage(ev.data);
    ws.onclose = (ev) => this.onClose(ws, ev);
    ws.onerror = () => {};  // onclose follows with the details
  }

  onMessage(data) {
    if (typeof data === 'string') {
      let msg;
      try {
        msg = parseServerMessage(data);
      } catch (e) {
        console.warn('embody: bad control message from the server', e);
        return;
      }
      this.onControl(msg);
      return;
    }
    if (frameKind(data) !== FRAME_KIND.SNAPSHOT) return;
    let snap;
    try {
      snap = decodeSnapshot(data);
    } catch (e) {
      console.warn('embody: dropped a bad snapshot', e);  // a server bug: drop the frame
      return;
    }
    this.dispatchEvent(new CustomEvent('snapshot', { detail: { snapshot: snap, received: performance.now() } }));
  }

  onControl(msg) {
    switch (msg.type) {
      case 'welcome':
        this.welcome = msg;
        this.attempt = 0;
        this.lastError = null;
        this.options.room = msg.room;
        this.setState('connected', { welcome: msg });
        this.dispatchEvent(new CustomEvent('welcome', { detail: msg }));
        // The server keeps a calibration per session: a new session (a reconnect) is told again.
        if (this.calibration) this.sendText(calibrateMessage(this.calibration.height, this.calibration.arm_span));
        clearInterval(this.pingTimer);
        this.pingTimer = setInterval(() => this.sendText(ping(performance.now())), 2000);
        break;
      case 'pong':
        this.rttMs = performance.now() - msg.t;
        break;
      case 'redirect':
        // The room lives on another node: go there and say hello again.
        this.url = msg.url;
        this.redirected = true;
        this.ws?.close(1000, 'redirect');
        break;
      case 'error': {
        this.lastError = msg;
        this.dispatchEvent(new CustomEvent('server-error', { detail: msg }));
        const refusedHello = !this.welcome;
        if (refusedHello && GIVE_UP_CODES.has(msg.code)) {
          this.fail(msg.code, msg.message, true);
          this.ws?.close(1000, 'refused');
        }
        break;
      }
      default:
        this.dispatchEvent(new CustomEvent(msg.type, { detail: msg }));
    }
  }

  onClose(ws, ev) {
    if (ws !== this.ws) return;
    clearInterval(this.pingTimer);
    this.ws = null;
    const wasConnected = !!this.welcome;
    this.welcome = null;
    this.dispatchEvent(new CustomEvent('disconnected', { detail: { code: ev.code, reason: ev.reason, wasConnected } }));
    if (this.stopped || this.state === 'error') return;
    if (this.redirected) {
      this.redirected = false;
      this.connect();
      return;
    }
    const code = ev.reason && ERRORS[ev.reason] ? ev.reason : null;
    if (GIVE_UP_CLOSE.has(ev.code) || (code && GIVE_UP_CODES.has(code))) {
      this.fail(code || `close_${ev.code}`, ev.reason || `closed with ${ev.code}`, true);
      return;
    }
    this.scheduleRetry(ev);
  }

  // Exponential backoff with jitter: 0.25 s, 0.5 s, 1 s, 2 s, then every 3 s.
  scheduleRetry(ev) {
    const delay = Math.min(3000, 250 * 2 ** this.attempt) * (0.8 + 0.4 * Math.random());
    this.attempt++;
    this.url = this.baseUrl;
    this.setState('connecting', { attempt: this.attempt, retryInMs: delay, closeCode: ev?.code });
    this.retryTimer = setTimeout(() => this.connect(), delay);
  }

  fail(code, message, final) {
    this.lastError = { code, message };
    this.setState('error', { code, message, final });
  }

  sendText(text) {
    if (this.ws && this.ws.readyState === WebSocket.OPEN) this.ws.send(text);
  }

  // Whether the server took the hands extension (welcome.features): only then may a pose frame
  // carry the hands block.
  get handsAccepted() {
    return !!this.welcome?.features?.includes('hands');
  }

  // Whether the server took the voice extension: only then may voice frames go, and only then do
  // snapshots carry the others' voices.
  get voiceAccepted() {
    return !!this.welcome?.features?.includes(FEATURES.VOICE);
  }

  // frame: {seq, capture_ms, data} (one Opus packet, see encodeVoice). True when sent. Voice that
  // would wait behind a slow link is dropped: late speech is worth less than a gap.
  sendVoice(frame) {
    if (!this.voiceAccepted || !this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    if (this.ws.bufferedAmount > 4096) return false;
    this.ws.send(encodeVoice(frame));
    return true;
  }

  // pose: {seq, client_time_ms, head, left, right, buttons, hands?} (see encodePose). True when sent.
  sendPose(pose) {
    if (!this.welcome || !this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    // Do not pile frames up behind a slow link: latest wins on the server anyway.
    if (this.ws.bufferedAmount > 96 * 8) return false;
    this.ws.send(encodePose(pose, pose.hands ? this.poseHandsBuffer : this.poseBuffer));
    return true;
  }

  setAvatar(avatar) {
    this.options.avatar = avatar;
    this.sendText(setAvatarMessage(avatar));
  }

  // The user's standing height and T arm span (metres, within the protocol's limits): sent now
  // when connected, and again after every welcome.
  calibrate(height, arm_span) {
    this.calibration = { height, arm_span };
    if (this.welcome) this.sendText(calibrateMessage(height, arm_span));
  }

  stop() {
    this.stopped = true;
    clearTimeout(this.retryTimer);
    clearInterval(this.pingTimer);
    if (this.ws) {
      try { this.ws.send(bye()); } catch { /* closing anyway */ }
      this.ws.close(1000, 'bye');
    }
    this.ws = null;
    this.setState('closed');
  }
}
