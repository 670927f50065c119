// Writes an offline run folder like `firebot slam --out` leaves, for the
// mock server: map.ply, trajectory.tum, keyframes.tum, groundtruth.tum,
// slam.json (with per-frame states) and eval.json.
//   node tests/web/make_run_dir.mjs OUT_DIR [--points N] [--no-extras]
// --no-extras leaves out groundtruth.tum and eval.json (a run without ground truth).
import fs from 'node:fs';
import path from 'node:path';
import { makePly } from './make_ply.mjs';
import { poseAt, tumLine } from './synthetic_scene.mjs';

const RATE_HZ = 20;
const DURATION_S = 60;
const T0 = 1000; // dataset time stamps rarely start at zero
const KEYFRAME_EVERY = 10;

function frameState(i, n) {
  if (i < 3) return 'not_initialised';
  if (i > 0.55 * n && i < 0.55 * n + 15) return 'lost';
  if (i >= 0.55 * n + 15 && i < 0.55 * n + 17) return 'relocalised';
  return 'tracking';
}

export function makeRunDir(out, { points = 20000, extras = true } = {}) {
  fs.mkdirSync(out, { recursive: true });
  const n = RATE_HZ * DURATION_S;
  const truth = [];
  const estimate = [];
  const frames = [];
  for (let i = 0; i < n; ++i) {
    const t = T0 + i / RATE_HZ;
    const phi = (2 * Math.PI * 0.97 * i) / n;
    const pose = poseAt(phi);
    truth.push({ t, pose });
    const state = frameState(i, n);
    frames.push({ index: i, t, state, map: 0, tracked: state === 'tracking' ? 250 + (i % 50) : 0, keypoints: 1400, keyframe: i % KEYFRAME_EVERY === 0 });
    // The estimate drifts a little from the truth, as a real one does.
    if (state === 'tracking' || state === 'relocalised') {
      const drift = 0.002 * i;
      estimate.push({ t, pose: { p: [pose.p[0] + drift * 0.3, pose.p[1] - drift * 0.1, pose.p[2] + drift * 0.2], q: pose.q } });
    }
  }
  const write = (name, text) => fs.writeFileSync(path.join(out, name), text);
  const tum = (poses) => `# t x y z qx qy qz qw\n${poses.map(({ t, pose }) => tumLine(t, pose)).join('\n')}\n`;
  fs.writeFileSync(path.join(out, 'map.ply'), makePly(points));
  write('trajectory.tum', tum(estimate));
  write('keyframes.tum', tum(estimate.filter((_, i) => i % KEYFRAME_EVERY === 0)));
  write('slam.json', JSON.stringify({
    schema: 'firebot.slam-run/1', completed: true,
    totals: { frames: n, tracked: estimate.length, maps: 1, keyframes: Math.ceil(estimate.length / KEYFRAME_EVERY), map_points: points },
    loop_closing: { enabled: true, loops: 1, merges: 0 },
    maps: [{ id: 0 }], frames,
  }));
  if (extras) {
    write('groundtruth.tum', tum(truth));
    write('eval.json', JSON.stringify({ schema: 'firebot.eval/1', ate: { rmse: 0.412, mean: 0.35, median: 0.33, max: 0.9 }, ate_percent_of_path: 1.23, path_length_m: 33.4 }));
  }
  return { poses: estimate.length, points };
}

if (import.meta.url === `file://${process.argv[1]}`) {
  const args = process.argv.slice(2);
  const out = args[0];
  const pointsAt = args.indexOf('--points');
  if (!out) {
    console.error('usage: node tests/web/make_run_dir.mjs OUT_DIR [--points N] [--no-extras]');
    process.exit(2);
  }
  const made = makeRunDir(out, { points: pointsAt > 0 ? Number(args[pointsAt + 1]) : 20000, extras: !args.includes('--no-extras') });
  console.log(`${out}: ${made.points} points, ${made.poses} poses`);
}
