// A position-only BufferGeometry whose capacity doubles, for the lines and
// markers that grow one pose at a time in live mode (trajectory, keyframes).
import * as THREE from 'three';

export class GrowingPositions {
  constructor(initialCapacity = 1024) {
    this.count = 0;
    this.visible = Infinity; // offline replay draws only a prefix
    this.array = new Float32Array(3 * initialCapacity);
    this.geometry = this.makeGeometry();
  }

  // points: array of [x, y, z]
  set(points) {
    this.count = 0;
    this.reserve(points.length);
    for (const p of points) this.array.set(p, 3 * this.count++);
    this.changed();
  }

  push(p) {
    this.reserve(this.count + 1);
    this.array.set(p, 3 * this.count++);
    this.changed();
  }

  // Draw only the first n points (the trajectory up to the slider's time).
  showFirst(n) {
    this.visible = n;
    this.geometry.setDrawRange(0, Math.min(this.count, this.visible));
  }

  reserve(n) {
    if (3 * n <= this.array.length) return;
    let capacity = this.array.length / 3;
    while (capacity < n) capacity *= 2;
    const bigger = new Float32Array(3 * capacity);
    bigger.set(this.array.subarray(0, 3 * this.count));
    this.array = bigger;
    // Keep the same geometry object (meshes hold it) but give it the new buffer.
    this.geometry.dispose();
    this.geometry.setAttribute('position', this.attribute());
  }

  changed() {
    this.geometry.getAttribute('position').needsUpdate = true;
    this.geometry.setDrawRange(0, Math.min(this.count, this.visible));
  }

  makeGeometry() {
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', this.attribute());
    return geometry;
  }

  attribute() {
    return new THREE.BufferAttribute(this.array, 3).setUsage(THREE.DynamicDrawUsage);
  }
}
