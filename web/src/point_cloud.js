// The map points as one THREE.Points: positions and colours in typed arrays
// whose capacity doubles as the live map grows, so an update costs only the
// points it touches. Live points are keyed by the SLAM's point id; a removal
// moves the last point into the freed slot, which keeps the drawn range dense.
import * as THREE from 'three';
import { THERMAL_LUT, HEIGHT_LUT, lutIndex, robustRange } from './colormap.js';

const INITIAL_CAPACITY = 4096;
const MAX_UPDATE_RUNS = 64; // more separate uploads than this cost more than one span
export const COLOUR_BY_THERMAL = 'thermal';
export const COLOUR_BY_HEIGHT = 'height';

export class PointCloud {
  constructor() {
    this.count = 0;
    this.capacity = 0;
    this.colourMode = COLOUR_BY_THERMAL;
    this.heightRange = [0, 1]; // of -y, fixed between full recolours
    this.slotOfId = new Map();
    this.idOfSlot = new Int32Array(0);
    this.positions = new Float32Array(0);
    this.intensity = new Float32Array(0);
    this.colours = new Uint8Array(0);
    this.material = new THREE.PointsMaterial({ size: 2, sizeAttenuation: false, vertexColors: true });
    this.object = new THREE.Points(new THREE.BufferGeometry(), this.material);
    // The bounding sphere would go stale with every live update; the cloud is
    // the scene's content, so culling it never pays anyway.
    this.object.frustumCulled = false;
    this.growTo(INITIAL_CAPACITY);
  }

  // Offline: the whole map at once, without ids (nothing will update it).
  // Takes the arrays over instead of copying them: a million points are 16 MB.
  setAll(positions, intensity) {
    this.clear();
    this.capacity = 0;
    this.positions = positions;
    this.intensity = intensity;
    this.colours = new Uint8Array(3 * intensity.length);
    this.idOfSlot = new Int32Array(0);
    this.growTo(Math.max(1, intensity.length)); // sized exactly: only the new geometry is made
    this.count = intensity.length;
    this.recolourAll();
  }

  clear() {
    this.count = 0;
    this.slotOfId.clear();
    this.markChanged(0, 0);
  }

  // flat: [id, x, y, z, intensity, ...] (API.md `points.upsert`).
  upsert(flat) {
    const n = Math.floor(flat.length / 5);
    this.growTo(this.count + n);
    const touched = [];
    for (let k = 0; k < n; ++k) {
      const id = flat[5 * k];
      let slot = this.slotOfId.get(id);
      if (slot === undefined) {
        slot = this.count++;
        this.slotOfId.set(id, slot);
        this.idOfSlot[slot] = id;
      }
      this.positions[3 * slot] = flat[5 * k + 1];
      this.positions[3 * slot + 1] = flat[5 * k + 2];
      this.positions[3 * slot + 2] = flat[5 * k + 3];
      this.intensity[slot] = flat[5 * k + 4];
      this.colourSlot(slot);
      touched.push(slot);
    }
    this.markSlotsChanged(touched);
  }

  remove(ids) {
    const touched = [];
    for (const id of ids) {
      const slot = this.slotOfId.get(id);
      if (slot === undefined) continue;
      this.slotOfId.delete(id);
      const last = --this.count;
      if (slot !== last) {
        this.moveSlot(last, slot);
        touched.push(slot);
      }
    }
    this.markSlotsChanged(touched.filter((slot) => slot < this.count));
  }

  setColourMode(mode) {
    this.colourMode = mode;
    this.recolourAll();
  }

  recolourAll() {
    if (this.colourMode === COLOUR_BY_HEIGHT) {
      this.heightRange = robustRange(this.count, (i) => -this.positions[3 * i + 1]);
    }
    for (let i = 0; i < this.count; ++i) this.colourSlot(i);
    this.markChanged(0, this.count);
  }

  colourSlot(slot) {
    const byHeight = this.colourMode === COLOUR_BY_HEIGHT;
    const lut = byHeight ? HEIGHT_LUT : THERMAL_LUT;
    const index = byHeight
      ? lutIndex(-this.positions[3 * slot + 1], this.heightRange[0], this.heightRange[1])
      : lutIndex(this.intensity[slot], 0, 255);
    this.colours[3 * slot] = lut[3 * index];
    this.colours[3 * slot + 1] = lut[3 * index + 1];
    this.colours[3 * slot + 2] = lut[3 * index + 2];
  }

  moveSlot(from, to) {
    this.positions.copyWithin(3 * to, 3 * from, 3 * from + 3);
    this.colours.copyWithin(3 * to, 3 * from, 3 * from + 3);
    this.intensity[to] = this.intensity[from];
    const id = this.idOfSlot[from];
    this.idOfSlot[to] = id;
    this.slotOfId.set(id, to);
  }

  // A GPU buffer cannot grow in place: a larger capacity means new arrays and
  // a new geometry (the old one is disposed to free its GPU memory).
  growTo(needed) {
    if (needed <= this.capacity) return;
    let capacity = this.capacity === 0 ? needed : Math.max(this.capacity, INITIAL_CAPACITY);
    while (capacity < needed) capacity *= 2;
    this.positions = grown(this.positions, 3 * capacity);
    this.colours = grown(this.colours, 3 * capacity);
    this.intensity = grown(this.intensity, capacity);
    this.idOfSlot = grown(this.idOfSlot, capacity);
    this.capacity = capacity;
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(this.positions, 3).setUsage(THREE.DynamicDrawUsage));
    geometry.setAttribute('color', new THREE.BufferAttribute(this.colours, 3, true).setUsage(THREE.DynamicDrawUsage));
    this.object.geometry.dispose();
    this.object.geometry = geometry;
    this.markChanged(0, this.count);
  }

  // Uploads only [first, first + n) of both attributes on the next render.
  markChanged(first, n) {
    const geometry = this.object.geometry;
    geometry.setDrawRange(0, this.count);
    if (n <= 0) return;
    for (const name of ['position', 'color']) {
      const attribute = geometry.getAttribute(name);
      attribute.addUpdateRange(3 * first, 3 * n);
      attribute.needsUpdate = true;
    }
  }

  // A live update touches a few slots anywhere in the cloud: upload them as
  // runs of neighbours, not everything from the lowest slot to the end
  // (a tablet would re-send megabytes ten times a second).
  markSlotsChanged(slots) {
    this.markChanged(0, 0);
    if (slots.length === 0) return;
    slots.sort((a, b) => a - b);
    const runs = [];
    let start = slots[0];
    let end = start + 1;
    for (const slot of slots) {
      if (slot > end) { runs.push([start, end]); start = slot; }
      end = Math.max(end, slot + 1);
    }
    runs.push([start, end]);
    if (runs.length > MAX_UPDATE_RUNS) return this.markChanged(slots[0], end - slots[0]);
    for (const [first, stop] of runs) this.markChanged(first, stop - first);
  }
}

function grown(array, length) {
  if (array.length === length) return array;
  const bigger = new array.constructor(length);
  bigger.set(array);
  return bigger;
}
