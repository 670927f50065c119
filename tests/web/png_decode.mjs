// Decodes the PNGs chromium's screenshots produce (8-bit RGB or RGBA,
// non-interlaced) into RGBA pixels, with node's zlib only.
import zlib from 'node:zlib';

const SIGNATURE = Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]);
const CHANNELS = { 2: 3, 6: 4 }; // colour type -> bytes per pixel

// -> {width, height, rgba: Uint8Array(width * height * 4)}
export function decodePng(buffer) {
  if (!buffer.subarray(0, 8).equals(SIGNATURE)) throw new Error('not a PNG');
  let header = null;
  const data = [];
  for (let o = 8; o < buffer.length;) {
    const length = buffer.readUInt32BE(o);
    const type = buffer.toString('latin1', o + 4, o + 8);
    const body = buffer.subarray(o + 8, o + 8 + length);
    if (type === 'IHDR') header = { width: body.readUInt32BE(0), height: body.readUInt32BE(4), depth: body[8], colourType: body[9], interlace: body[12] };
    if (type === 'IDAT') data.push(body);
    if (type === 'IEND') break;
    o += 12 + length;
  }
  const channels = CHANNELS[header?.colourType];
  if (!header || header.depth !== 8 || !channels || header.interlace !== 0) throw new Error(`unsupported PNG ${JSON.stringify(header)}`);
  const rows = unfilter(zlib.inflateSync(Buffer.concat(data)), header.width, header.height, channels);
  return { width: header.width, height: header.height, rgba: toRgba(rows, header.width * header.height, channels) };
}

// Undoes the per-row filters (PNG spec, section 9).
function unfilter(raw, width, height, channels) {
  const stride = width * channels;
  const out = new Uint8Array(stride * height);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)];
    const line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    const row = y * stride;
    for (let x = 0; x < stride; ++x) {
      const a = x >= channels ? out[row + x - channels] : 0;
      const b = y > 0 ? out[row - stride + x] : 0;
      const c = x >= channels && y > 0 ? out[row - stride + x - channels] : 0;
      out[row + x] = (line[x] + predict(filter, a, b, c)) & 0xff;
    }
  }
  return out;
}

function predict(filter, a, b, c) {
  switch (filter) {
    case 0: return 0;
    case 1: return a;
    case 2: return b;
    case 3: return (a + b) >> 1;
    case 4: {
      const p = a + b - c;
      const pa = Math.abs(p - a), pb = Math.abs(p - b), pc = Math.abs(p - c);
      return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
    }
    default: throw new Error(`bad PNG filter ${filter}`);
  }
}

function toRgba(pixels, count, channels) {
  if (channels === 4) return pixels;
  const rgba = new Uint8Array(count * 4);
  for (let i = 0; i < count; ++i) {
    rgba[4 * i] = pixels[3 * i];
    rgba[4 * i + 1] = pixels[3 * i + 1];
    rgba[4 * i + 2] = pixels[3 * i + 2];
    rgba[4 * i + 3] = 255;
  }
  return rgba;
}
