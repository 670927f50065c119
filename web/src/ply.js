// Reads map.ply, the binary little-endian PLY the SLAM writes (web/API.md):
// a text header up to "end_header\n", then N records of 24 bytes
// (float x, y, z, intensity; uint32 observations, map_id).
// It decodes the body as it downloads (readPlyResponse), so a million-point
// map is parsed by the time its last byte arrives, instead of after.

const RECORD_BYTES = 24;
const MAX_HEADER_BYTES = 64 * 1024; // a header of ours is a few hundred bytes
const END_HEADER = 'end_header\n';

// The property lines the record layout above implies, in order; PLY allows
// two spellings of each type.
const EXPECTED_PROPERTIES = [
  ['float', 'x'], ['float', 'y'], ['float', 'z'], ['float', 'intensity'],
  ['uint', 'observations'], ['uint', 'map_id'],
];
const TYPE_SPELLINGS = { float: ['float', 'float32'], uint: ['uint', 'uint32'] };

// The result of both readers: what the page draws (observations and map_id
// are checked in the header but not read).
// -> {count, positions: Float32Array(3N), intensity: Float32Array(N)}
export function parsePly(buffer) {
  const reader = new PlyReader();
  reader.push(new Uint8Array(buffer));
  return reader.finish();
}

export async function readPlyResponse(response) {
  const reader = new PlyReader();
  const stream = response.body.getReader();
  for (;;) {
    const { done, value } = await stream.read();
    if (done) return reader.finish();
    reader.push(value);
  }
}

// Takes the file in chunks of any size; a record may straddle two chunks.
export class PlyReader {
  constructor() {
    this.headerChunks = [];
    this.headerLength = 0;
    this.count = null; // known once the header is complete
    this.decoded = 0;
    this.partial = new Uint8Array(RECORD_BYTES); // the start of a straddling record
    this.partialLength = 0;
  }

  push(chunk) {
    const body = this.count === null ? this.takeHeader(chunk) : chunk;
    if (body && body.length > 0) this.takeBody(body);
  }

  finish() {
    if (this.count === null) throw new Error('map.ply: not a PLY file (no "end_header")');
    if (this.decoded < this.count) {
      throw new Error(`map.ply is truncated: the header says ${this.count} points, the file has ${this.decoded}`);
    }
    return { count: this.count, positions: this.positions, intensity: this.intensity };
  }

  // -> the body bytes of this chunk once the header is complete, else null.
  takeHeader(chunk) {
    this.headerChunks.push(chunk);
    this.headerLength += chunk.length;
    const bytes = concat(this.headerChunks, this.headerLength);
    // latin1 maps each byte to one character, so string indices are byte offsets.
    const text = new TextDecoder('latin1').decode(bytes.subarray(0, MAX_HEADER_BYTES));
    const end = text.indexOf(END_HEADER);
    if (end < 0) {
      if (this.headerLength >= MAX_HEADER_BYTES) throw new Error('map.ply: not a PLY file (no "end_header")');
      this.headerChunks = [bytes];
      return null;
    }
    this.count = parseHeader(text.slice(0, end));
    this.positions = new Float32Array(3 * this.count);
    this.intensity = new Float32Array(this.count);
    this.headerChunks = null;
    return bytes.subarray(end + END_HEADER.length);
  }

  takeBody(bytes) {
    let offset = 0;
    if (this.partialLength > 0) {
      offset = Math.min(bytes.length, RECORD_BYTES - this.partialLength);
      this.partial.set(bytes.subarray(0, offset), this.partialLength);
      this.partialLength += offset;
      if (this.partialLength < RECORD_BYTES) return;
      this.decodeRecords(new DataView(this.partial.buffer), 0, 1);
      this.partialLength = 0;
    }
    const whole = Math.floor((bytes.length - offset) / RECORD_BYTES);
    if (this.decoded + whole > this.count) throw new Error(`map.ply is longer than the ${this.count} points its header says`);
    this.decodeRecords(new DataView(bytes.buffer, bytes.byteOffset, bytes.length), offset, whole);
    const rest = bytes.subarray(offset + whole * RECORD_BYTES);
    if (rest.length > 0 && this.decoded >= this.count) throw new Error(`map.ply is longer than the ${this.count} points its header says`);
    this.partial.set(rest);
    this.partialLength = rest.length;
  }

  // DataView reads little-endian on any host, at any (unaligned) offset.
  decodeRecords(view, offset, n) {
    const { positions, intensity } = this;
    for (let k = 0, i = this.decoded, o = offset; k < n; ++k, ++i, o += RECORD_BYTES) {
      positions[3 * i] = view.getFloat32(o, true);
      positions[3 * i + 1] = view.getFloat32(o + 4, true);
      positions[3 * i + 2] = view.getFloat32(o + 8, true);
      intensity[i] = view.getFloat32(o + 12, true);
    }
    this.decoded += n;
  }
}

// The header text before "end_header" -> N; throws on any layout but ours.
function parseHeader(text) {
  const lines = text.split('\n').map((l) => l.replace(/\r$/, '').trim())
    .filter((l) => l && !l.startsWith('comment') && !l.startsWith('obj_info'));
  if (lines[0] !== 'ply') throw new Error('map.ply: not a PLY file (no "ply" line)');
  if (lines[1] !== 'format binary_little_endian 1.0') throw new Error(`map.ply: unsupported format "${lines[1]}"`);
  const elements = lines.filter((l) => l.startsWith('element'));
  const match = elements.length === 1 && /^element vertex (\d+)$/.exec(elements[0]);
  if (!match) throw new Error(`map.ply: expected one "element vertex N" line, got ${JSON.stringify(elements)}`);
  checkProperties(lines.filter((l) => l.startsWith('property')));
  return Number(match[1]);
}

function checkProperties(propertyLines) {
  const ok = propertyLines.length === EXPECTED_PROPERTIES.length && EXPECTED_PROPERTIES.every(([type, name], i) => {
    const [, actualType, actualName] = propertyLines[i].split(/\s+/);
    return TYPE_SPELLINGS[type].includes(actualType) && actualName === name;
  });
  if (!ok) throw new Error(`map.ply: unexpected properties ${JSON.stringify(propertyLines)}`);
}

function concat(chunks, length) {
  if (chunks.length === 1) return chunks[0];
  const bytes = new Uint8Array(length);
  let offset = 0;
  for (const chunk of chunks) { bytes.set(chunk, offset); offset += chunk.length; }
  return bytes;
}
