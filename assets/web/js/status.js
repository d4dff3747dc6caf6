// The status line (top left) and document.body.dataset.embodyStatus (connecting | connected |
// error), which tests and people debugging read.
export class StatusLine {
  constructor(element, banner) {
    this.element = element;
    this.banner = banner;
    this.bannerTimer = null;
    this.set('connecting', 'connecting...');
  }

  set(status, text) {
    document.body.dataset.embodyStatus = status;
    this.element.textContent = text;
  }

  connected({ room, users, latencyMs, tickRate, mode }) {
    const lat = latencyMs === null || latencyMs === undefined ? '-' : `${Math.round(latencyMs)} ms`;
    this.set('connected', `connected · room ${room} · ${users} user${users === 1 ? '' : 's'} · latency ${lat} · ${tickRate} Hz · ${mode}`);
  }

  // A message that stays (sticky) or fades after a few seconds.
  message(text, sticky = false) {
    clearTimeout(this.bannerTimer);
    this.banner.textContent = text;
    this.banner.hidden = !text;
    if (text && !sticky) this.bannerTimer = setTimeout(() => { this.banner.hidden = true; }, 5000);
  }
}
