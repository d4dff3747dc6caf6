// A small PNG reader (8-bit RGB / RGBA, not interlaced: what Chromium's screenshots are) and the
// pixel statistics the tests use to tell that a screenshot shows avatars.
import { inflateSync } from 'node:zlib';

export function decodePng(buf) {
  const sig = [137, 80, 78, 71, 13, 10, 26, 10];
  sig.forEach((b, i) => { if (buf[i] !== b) throw new Error('not a PNG'); });
  let at = 8;
  let width = 0, height = 0, colorType = 0, bitDepth = 0, interlace = 0;
  const idat = [];
  while (at < buf.length) {
    const len = buf.readUInt32BE(at);
    const type = buf.toString('latin1', at + 4, at + 8);
    const data = buf.subarray(at + 8, at + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0);
      height = data.readUInt32BE(4);
      bitDepth = data[8];
      colorType = data[9];
      interlace = data[12];
    } else if (type === 'IDAT') idat.push(data);
    else if (type === 'IEND') break;
    at += 12 + len;
  }
  if (bitDepth !== 8 || interlace !== 0 || (colorType !== 2 && colorType !== 6))
    throw new Error(`unsupported PNG (depth ${bitDepth}, color type ${colorType}, interlace ${interlace})`);
  const bpp = colorType === 6 ? 4 : 3;
  const raw = inflateSync(Buffer.concat(idat));
  const stride = width * bpp;
  const out = Buffer.alloc(width * height * 4);
  let prev = Buffer.alloc(stride);
  for (let y = 0; y < height; y++) {
    const filter = raw[y * (stride + 1)];
    const line = Buffer.from(raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1)));
    for (let x = 0; x < stride; x++) {
      const a = x >= bpp ? line[x - bpp] : 0;
      const b = prev[x];
      const c = x >= bpp ? prev[x - bpp] : 0;
      let v = line[x];
      switch (filter) {
        case 1: v += a; break;
        case 2: v += b; break;
        case 3: v += (a + b) >> 1; break;
        case 4: {
          const p = a + b - c;
          const pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
          v += pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
          break;
        }
        default: break;
      }
      line[x] = v & 0xff;
    }
    for (let x = 0; x < width; x++) {
      out[(y * width + x) * 4] = line[x * bpp];
      out[(y * width + x) * 4 + 1] = line[x * bpp + 1];
      out[(y * width + x) * 4 + 2] = line[x * bpp + 2];
      out[(y * width + x) * 4 + 3] = bpp === 4 ? line[x * bpp + 3] : 255;
    }
    prev = line;
  }
  return { width, height, data: out };
}

// Hue (degrees), saturation and value of an 8-bit RGB pixel.
function hsv(r, g, b) {
  const max = Math.max(r, g, b), min = Math.min(r, g, b), d = max - min;
  let h = 0;
  if (d) {
    if (max === r) h = ((g - b) / d) % 6;
    else if (max === g) h = (b - r) / d + 2;
    else h = (r - g) / d + 4;
    h *= 60;
    if (h < 0) h += 360;
  }
  return [h, max ? d / max : 0, max / 255];
}

// The body colours of the default avatars (assets/avatars/generate_avatars.py) as they render
// (lit, and paler in the mirror): hue range in degrees (red wraps below 0) and least saturation
// (the room's background and floor are a grey blue of saturation up to 0.35).
// The skin tones are paler (saturation under 0.2) or more yellow (hue above 20) than the bodies.
export const BODY_HUES = {
  embody_mixamo_t: [195, 235, 0.45],
  embody_blender_a: [-10, 16, 0.28],
  embody_compact_zup: [90, 160, 0.2],
};

// Counts, per avatar id, the strongly coloured pixels of its body hue, skipping `exclude`
// rectangles ({x, y, width, height} in pixels: the HUD). Also counts pixels that differ from
// the first pixel's colour (the background), as a measure of "not blank".
export function colourCounts(img, exclude = []) {
  const counts = Object.fromEntries(Object.keys(BODY_HUES).map((k) => [k, 0]));
  let notBackground = 0;
  const bg = [img.data[0], img.data[1], img.data[2]];
  for (let y = 0; y < img.height; y++) {
    for (let x = 0; x < img.width; x++) {
      if (exclude.some((r) => x >= r.x && x < r.x + r.width && y >= r.y && y < r.y + r.height)) continue;
      const i = (y * img.width + x) * 4;
      const r = img.data[i], g = img.data[i + 1], b = img.data[i + 2];
      if (Math.abs(r - bg[0]) + Math.abs(g - bg[1]) + Math.abs(b - bg[2]) > 30) notBackground++;
      const [h, s, v] = hsv(r, g, b);
      if (v < 0.3) continue;
      const hh = h > 340 ? h - 360 : h;
      for (const [id, [lo, hi, smin]] of Object.entries(BODY_HUES)) if (hh >= lo && hh <= hi && s >= smin) counts[id]++;
    }
  }
  return { counts, notBackground, total: img.width * img.height };
}
