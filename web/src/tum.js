// Reads TUM trajectory text (trajectory.tum, keyframes.tum, groundtruth.tum):
// one pose a line, "t x y z qx qy qz qw", '#' starts a comment line.
// Poses everywhere in the page are {t, p: [x, y, z], q: [x, y, z, w]}
// (three.js's quaternion order), camera centre and rotation camera -> world.

export function parseTum(text, name = 'trajectory') {
  const poses = [];
  const lines = text.split('\n');
  for (let n = 0; n < lines.length; ++n) {
    const line = lines[n].trim();
    if (!line || line.startsWith('#')) continue;
    const v = line.split(/\s+/).map(Number);
    if (v.length < 8 || v.slice(0, 8).some((x) => !Number.isFinite(x))) {
      throw new Error(`${name}: line ${n + 1} is not "t x y z qx qy qz qw": "${line}"`);
    }
    poses.push({ t: v[0], p: [v[1], v[2], v[3]], q: [v[4], v[5], v[6], v[7]] });
  }
  // The replay slider searches by time, so the order must hold.
  poses.sort((a, b) => a.t - b.t);
  return poses;
}

// Index of the last pose with t <= time (0 when time is before the first).
export function indexAtTime(poses, time) {
  let lo = 0;
  let hi = poses.length - 1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (poses[mid].t <= time) lo = mid; else hi = mid - 1;
  }
  return lo;
}

// Index of the element whose t is nearest to time (elements sorted by t).
export function nearestIndex(items, time) {
  if (items.length === 0) return -1;
  const i = indexAtTime(items, time);
  const next = Math.min(i + 1, items.length - 1);
  return Math.abs(items[next].t - time) < Math.abs(items[i].t - time) ? next : i;
}
