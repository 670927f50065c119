// window.firebotView: what the browser test (tests/web/view_test.mjs) reads
// to check the page, kept current by main.js. Plain data only.
const RATE_WINDOW_MS = 2000;
const LATENCIES_KEPT = 50;

export const hooks = {
  mode: null,
  ready: false,          // true once the first data is drawn
  error: null,           // the message of a failure that stopped the page
  pointCount: 0,
  trajectoryPoses: 0,
  framesReceived: 0,
  eventRateHz: 0,        // frame events per second over the last 2 s
  lastLatencyMs: null,   // Date.now() - tracked_ms of the last frame
  maxLatencyMs: null,
  latencies: [],         // the last 50
  connection: null,
  slider: { t: null, index: null },
  timeRange: null,       // offline: [t0, t1] of the trajectory
  currentPose: null,     // {t, p, q} drawn as the current camera
  loadMs: null,          // ms from page start (navigation) to the map drawn
  setTime: () => {},     // offline: moves the replay slider
};
window.firebotView = hooks;

const frameTimes = [];

export function recordFrame(frame) {
  const now = Date.now();
  hooks.framesReceived++;
  frameTimes.push(now);
  updateEventRate(now);
  if (Number.isFinite(frame.tracked_ms)) {
    const latency = now - frame.tracked_ms;
    hooks.lastLatencyMs = latency;
    hooks.maxLatencyMs = Math.max(hooks.maxLatencyMs ?? latency, latency);
    hooks.latencies.push(latency);
    if (hooks.latencies.length > LATENCIES_KEPT) hooks.latencies.shift();
  }
}

// Also called on a timer, so the rate falls to zero when the frames stop.
export function updateEventRate(now = Date.now()) {
  while (frameTimes.length && frameTimes[0] < now - RATE_WINDOW_MS) frameTimes.shift();
  hooks.eventRateHz = frameTimes.length / (RATE_WINDOW_MS / 1000);
}

export function markReady() {
  if (hooks.ready) return;
  hooks.ready = true;
  hooks.loadMs = performance.now();
}
