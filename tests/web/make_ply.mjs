// Writes a binary little-endian PLY map as the SLAM does (web/API.md
// "map.ply"): N random points on the synthetic corridor's walls and floor.
//   node tests/web/make_ply.mjs OUT.ply N [--seed S]
import fs from 'node:fs';
import { randomGenerator, wallPoint } from './synthetic_scene.mjs';

const RECORD_BYTES = 24;

export function plyHeader(count) {
  return ['ply', 'format binary_little_endian 1.0', 'comment firebot operator-view test map',
    `element vertex ${count}`, 'property float x', 'property float y', 'property float z',
    'property float intensity', 'property uint observations', 'property uint map_id', 'end_header', ''].join('\n');
}

export function makePly(count, seed = 1) {
  const random = randomGenerator(seed);
  const header = Buffer.from(plyHeader(count), 'latin1');
  const body = Buffer.alloc(count * RECORD_BYTES);
  for (let i = 0; i < count; ++i) {
    const [x, y, z, intensity] = wallPoint(random);
    const o = i * RECORD_BYTES;
    body.writeFloatLE(x, o);
    body.writeFloatLE(y, o + 4);
    body.writeFloatLE(z, o + 8);
    body.writeFloatLE(intensity, o + 12);
    body.writeUInt32LE(2 + Math.floor(random() * 20), o + 16);
    body.writeUInt32LE(0, o + 20);
  }
  return Buffer.concat([header, body]);
}

if (import.meta.url === `file://${process.argv[1]}`) {
  const [out, countText] = process.argv.slice(2);
  const seedAt = process.argv.indexOf('--seed');
  const count = Number(countText);
  if (!out || !Number.isInteger(count) || count < 0) {
    console.error('usage: node tests/web/make_ply.mjs OUT.ply N [--seed S]');
    process.exit(2);
  }
  fs.writeFileSync(out, makePly(count, seedAt > 0 ? Number(process.argv[seedAt + 1]) : 1));
  console.log(`${out}: ${count} points`);
}
