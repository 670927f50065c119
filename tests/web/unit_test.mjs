// Unit tests of the page's data modules that need no browser (node's test
// runner): the PLY and TUM parsers and the live point cloud's bookkeeping.
//   node --test tests/web/unit_test.mjs
// web/src imports 'three' as a bare name; node resolves it from web/node_modules.
import test from 'node:test';
import assert from 'node:assert/strict';
import { makePly, plyHeader } from './make_ply.mjs';
import { parsePly, PlyReader } from '../../web/src/ply.js';
import { parseTum, indexAtTime, nearestIndex } from '../../web/src/tum.js';

const arrayBufferOf = (buffer) => buffer.buffer.slice(buffer.byteOffset, buffer.byteOffset + buffer.byteLength);

test('parsePly reads every record of a map written like the SLAM writes it', () => {
  const bytes = makePly(1000, 3);
  const map = parsePly(arrayBufferOf(bytes));
  assert.equal(map.count, 1000);
  const header = plyHeader(1000).length;
  for (const i of [0, 1, 499, 999]) {
    const o = header + 24 * i;
    assert.equal(map.positions[3 * i], bytes.readFloatLE(o));
    assert.equal(map.positions[3 * i + 2], bytes.readFloatLE(o + 8));
    assert.equal(map.intensity[i], bytes.readFloatLE(o + 12));
  }
});

test('parsePly takes the SLAM header (comment, uint) and the uint32/float32 spellings, at any header length', () => {
  for (const extra of ['', 'comment x\n', 'comment xy\n', 'comment xyz\n']) {
    const text = plyHeader(2).replace('end_header\n', '').replace('property uint map_id', 'property uint32 map_id') + extra + 'end_header\n';
    const body = Buffer.alloc(48);
    body.writeFloatLE(1.5, 0); body.writeFloatLE(-2, 28); body.writeFloatLE(200, 36);
    const map = parsePly(arrayBufferOf(Buffer.concat([Buffer.from(text, 'latin1'), body])));
    assert.deepEqual([map.positions[0], map.positions[4], map.intensity[1]], [1.5, -2, 200]);
  }
});

test('PlyReader gives the same map from chunks of any size, records straddling them', () => {
  const bytes = new Uint8Array(makePly(3000, 5));
  const whole = parsePly(bytes.buffer);
  for (const size of [1, 7, 23, 24, 25, 1000, 65536]) {
    const reader = new PlyReader();
    for (let o = 0; o < bytes.length; o += size) reader.push(bytes.subarray(o, o + size));
    const map = reader.finish();
    assert.deepEqual(map.positions, whole.positions, `chunks of ${size}`);
    assert.deepEqual(map.intensity, whole.intensity, `chunks of ${size}`);
  }
});

test('parsePly refuses a truncated body, another layout and another format', () => {
  const good = makePly(10);
  assert.throws(() => parsePly(arrayBufferOf(good.subarray(0, good.length - 1))), /truncated/);
  const swapped = Buffer.from(good.toString('latin1').replace('property float y', 'property float q'), 'latin1');
  assert.throws(() => parsePly(arrayBufferOf(swapped)), /unexpected properties/);
  const ascii = Buffer.from(good.toString('latin1').replace('binary_little_endian', 'ascii'), 'latin1');
  assert.throws(() => parsePly(arrayBufferOf(ascii)), /unsupported format/);
  assert.throws(() => parsePly(new ArrayBuffer(8)), /not a PLY/);
  assert.throws(() => parsePly(arrayBufferOf(Buffer.concat([good, Buffer.alloc(24)]))), /longer than/);
  assert.throws(() => parsePly(arrayBufferOf(Buffer.concat([good, Buffer.alloc(3)]))), /longer than/);
});

test('parsePly reads a million points in well under a second', () => {
  const bytes = arrayBufferOf(makePly(1000000));
  const start = performance.now();
  const map = parsePly(bytes);
  const ms = performance.now() - start;
  assert.equal(map.count, 1000000);
  assert.ok(ms < 500, `${ms.toFixed(0)} ms`);
});

test('parseTum skips comments and blank lines, sorts by time and names a bad line', () => {
  const poses = parseTum('# t x y z qx qy qz qw\n2 1 2 3 0 0 0 1\n\n1 4 5 6 0 0 0 1\n');
  assert.deepEqual(poses.map((p) => p.t), [1, 2]);
  assert.deepEqual(poses[0].p, [4, 5, 6]);
  assert.deepEqual(poses[1].q, [0, 0, 0, 1]);
  assert.throws(() => parseTum('1 2 3\n', 'keyframes.tum'), /keyframes.tum: line 1/);
});

test('indexAtTime and nearestIndex find poses and frames by time', () => {
  const items = [0, 1, 2, 3].map((t) => ({ t }));
  assert.equal(indexAtTime(items, -5), 0);
  assert.equal(indexAtTime(items, 1.9), 1);
  assert.equal(indexAtTime(items, 9), 3);
  assert.equal(nearestIndex(items, 1.6), 2);
  assert.equal(nearestIndex(items, 1.4), 1);
  assert.equal(nearestIndex([], 1), -1);
});

test('PointCloud upserts, moves, removes and grows by id', async () => {
  const { PointCloud } = await import('../../web/src/point_cloud.js');
  const cloud = new PointCloud();
  const flat = [];
  for (let id = 0; id < 5000; ++id) flat.push(id, id, 0, 0, 100); // more than the first capacity
  cloud.upsert(flat);
  assert.equal(cloud.count, 5000);
  assert.ok(cloud.capacity >= 5000);
  cloud.upsert([42, 1, 2, 3, 255]); // a point already shown moves
  assert.equal(cloud.count, 5000);
  assert.deepEqual([...cloud.positions.subarray(3 * 42, 3 * 42 + 3)], [1, 2, 3]);
  cloud.remove([0, 4999, 123456]); // an unknown id is ignored
  assert.equal(cloud.count, 4998);
  // The last point filled the freed slot 0; every id still finds its own point.
  for (const id of [1, 42, 4998]) {
    const slot = cloud.slotOfId.get(id);
    assert.equal(cloud.idOfSlot[slot], id);
    assert.equal(cloud.positions[3 * slot], id === 42 ? 1 : id);
  }
  assert.equal(cloud.object.geometry.drawRange.count, 4998);
  cloud.clear();
  assert.equal(cloud.count, 0);
  assert.equal(cloud.slotOfId.size, 0);
});

test('PointCloud.setAll takes the arrays over and draws all of them', async () => {
  const { PointCloud } = await import('../../web/src/point_cloud.js');
  const cloud = new PointCloud();
  const positions = new Float32Array([0, 1, 2, 3, 4, 5]);
  cloud.setAll(positions, new Float32Array([0, 255]));
  assert.equal(cloud.count, 2);
  assert.equal(cloud.object.geometry.getAttribute('position').array, positions);
  assert.equal(cloud.object.geometry.drawRange.count, 2);
  assert.notDeepEqual([...cloud.colours.subarray(0, 3)], [...cloud.colours.subarray(3, 6)]);
});

test('PointCloud uploads only the slots an update touched', async () => {
  const { PointCloud } = await import('../../web/src/point_cloud.js');
  const cloud = new PointCloud();
  const flat = [];
  for (let id = 0; id < 10; ++id) flat.push(id, 0, 0, 0, 0);
  cloud.upsert(flat);
  const ranges = () => cloud.object.geometry.getAttribute('position').updateRanges.map((r) => [r.start, r.count]);
  cloud.object.geometry.getAttribute('position').clearUpdateRanges(); // as a render would
  cloud.upsert([2, 1, 1, 1, 9, 3, 1, 1, 1, 9, 7, 1, 1, 1, 9]);
  assert.deepEqual(ranges(), [[6, 6], [21, 3]]);
});

test('GrowingPositions keeps its points when it grows and draws only the shown prefix', async () => {
  const { GrowingPositions } = await import('../../web/src/growing_positions.js');
  const line = new GrowingPositions(2);
  for (let i = 0; i < 5; ++i) line.push([i, 0, 0]);
  assert.deepEqual([...line.array.subarray(0, 15)].filter((_, k) => k % 3 === 0), [0, 1, 2, 3, 4]);
  assert.equal(line.geometry.getAttribute('position').array, line.array);
  line.showFirst(3);
  assert.equal(line.geometry.drawRange.count, 3);
});
