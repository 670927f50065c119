// A synthetic run for developing and testing the operator view without the
// SLAM: a camera driving once around an elliptical corridor (x-z plane,
// y down like the SLAM's world frame) whose walls and floor carry the map
// points, with a hot spot (the "fire") at the far end.

export const CORRIDOR = { a: 4, b: 6, halfWidth: 1.5, ceilingY: -1.0, floorY: 1.2 };
export const FIRE = [8, 0, 0]; // at phi = pi, the far end of the loop

// A seeded generator (mulberry32), so fixtures are the same on every run.
export function randomGenerator(seed = 1) {
  let state = seed >>> 0;
  return () => {
    state = (state + 0x6d2b79f5) >>> 0;
    let t = state;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

// The camera at loop angle phi (0 = start at the origin looking along +z):
// {p: [x, y, z], q: [x, y, z, w]} with the camera's +z along the corridor.
export function poseAt(phi) {
  const { a, b } = CORRIDOR;
  const p = [a * (1 - Math.cos(phi)), 0, b * Math.sin(phi)];
  const yaw = Math.atan2(a * Math.sin(phi), b * Math.cos(phi)); // heading from +z towards +x
  return { p, q: [0, Math.sin(yaw / 2), 0, Math.cos(yaw / 2)] };
}

// One map point on a wall or the floor near loop angle phi: [x, y, z, intensity].
export function wallPoint(random, phi = 2 * Math.PI * random()) {
  const { a, b, halfWidth, ceilingY, floorY } = CORRIDOR;
  const centre = poseAt(phi).p;
  const tangent = [a * Math.sin(phi), b * Math.cos(phi)];
  const norm = Math.hypot(tangent[0], tangent[1]);
  const normal = [tangent[1] / norm, -tangent[0] / norm];
  const onFloor = random() < 0.3;
  const side = onFloor ? 2 * random() - 1 : random() < 0.5 ? -1 : 1;
  const offset = side * halfWidth + (onFloor ? 0 : 0.05 * (random() - 0.5));
  const x = centre[0] + offset * normal[0];
  const z = centre[2] + offset * normal[1];
  const y = onFloor ? floorY + 0.02 * (random() - 0.5) : ceilingY + (floorY - ceilingY) * random();
  return [x, y, z, intensityAt(x, y, z, random)];
}

// Cold walls (60-120 grey levels) and hot surfaces near the fire (up to 255).
export function intensityAt(x, y, z, random) {
  const distance = Math.hypot(x - FIRE[0], y - FIRE[1], z - FIRE[2]);
  const heat = Math.max(0, 1 - distance / 3);
  return Math.min(255, 60 + 60 * random() + 200 * heat * heat);
}

// A TUM line "t x y z qx qy qz qw".
export function tumLine(t, { p, q }) {
  return [t, ...p, ...q].map((v) => +v.toFixed(6)).join(' ');
}
