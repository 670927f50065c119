// Colour ramps as 256-entry RGB lookup tables, shared by the 3D map and the plan.
// Thermal intensity uses an inferno-like ramp (dark -> purple -> red -> yellow
// -> white) so the hot surfaces, the fire, are the brightest points; its
// dark end is lifted so cold points stay visible on the dark background.

const THERMAL_STOPS = [
  [0.0, [45, 20, 90]], [0.25, [100, 25, 120]], [0.5, [190, 55, 85]],
  [0.75, [248, 140, 20]], [0.9, [250, 215, 60]], [1.0, [255, 255, 200]],
];
// Height: blue (floor) -> green -> yellow (ceiling), nothing like the thermal ramp.
const HEIGHT_STOPS = [
  [0.0, [40, 70, 200]], [0.35, [30, 170, 200]], [0.65, [90, 200, 90]], [1.0, [240, 230, 80]],
];

export const THERMAL_LUT = buildLut(THERMAL_STOPS);
export const HEIGHT_LUT = buildLut(HEIGHT_STOPS);

function buildLut(stops) {
  const lut = new Uint8Array(256 * 3);
  for (let i = 0; i < 256; ++i) {
    const x = i / 255;
    let s = 0;
    while (s < stops.length - 2 && x > stops[s + 1][0]) ++s;
    const [x0, c0] = stops[s];
    const [x1, c1] = stops[s + 1];
    const f = Math.min(1, Math.max(0, (x - x0) / (x1 - x0)));
    for (let k = 0; k < 3; ++k) lut[3 * i + k] = Math.round(c0[k] + f * (c1[k] - c0[k]));
  }
  return lut;
}

// value in [lo, hi] -> LUT index 0..255 (clamped).
export function lutIndex(value, lo, hi) {
  const f = hi > lo ? (value - lo) / (hi - lo) : 0.5;
  return Math.max(0, Math.min(255, Math.round(f * 255)));
}

// A robust [lo, hi] of values (2nd and 98th percentile of up to 4000 samples):
// a few stray points far above or below must not flatten the height ramp.
export function robustRange(count, valueAt) {
  if (count === 0) return [0, 1];
  const step = Math.max(1, Math.floor(count / 4000));
  const sample = [];
  for (let i = 0; i < count; i += step) sample.push(valueAt(i));
  sample.sort((a, b) => a - b);
  const lo = sample[Math.floor(0.02 * (sample.length - 1))];
  const hi = sample[Math.ceil(0.98 * (sample.length - 1))];
  return hi > lo ? [lo, hi] : [lo - 0.5, lo + 0.5];
}
