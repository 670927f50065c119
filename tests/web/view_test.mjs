// The operator view's browser test: headless chromium opens the page at
// --url (the mock server or the C++ server) and checks what a person would see.
//   node tests/web/view_test.mjs --mode offline --url URL [--expect-points N] [--screenshot FILE.png]
//   node tests/web/view_test.mjs --mode live --url URL [--seconds 5] [--min-rate 4] [--max-latency-ms 250]
//        [--latency-stat max|p95] [--screenshot FILE.png]
//   node tests/web/view_test.mjs --mode bigmap --url URL --expect-points N --max-load-ms 3000
// Also: --viewport WxH (default 1280x800), --chromium PATH (default /usr/bin/chromium).
// Prints "PASS name: detail" / "FAIL name: detail" per check, a summary line,
// and the measurements as JSON on the last line. Exit 0: all passed, 1: a
// check failed, 2: bad usage, 77: chromium or puppeteer-core missing (skip).
// The whole run stays under 60 s, whatever the page or the server do.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';
import { decodePng } from './png_decode.mjs';

const SCRIPT_DIR = path.dirname(fileURLToPath(import.meta.url));
const EXIT_SKIP = 77;
const DEADLINE_MS = 55000;
// The flags every chromium of ours runs with (root, no network, no GPU):
// WebGL then runs on SwiftShader, asked for explicitly as chromium no longer
// falls back to it silently.
const CHROMIUM_FLAGS = [
  '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-dev-shm-usage',
];
const BACKGROUND = [11, 15, 20]; // #0b0f14, the map's and the plan's clear colour
const GRID = [51, 65, 85];       // #334155, the floor grid: not content either

const results = [];
const measurements = {};
let browser = null;
let userDataDir = null;

function check(name, ok, detail) {
  results.push({ name, ok });
  console.log(`${ok ? 'PASS' : 'FAIL'} ${name}: ${detail}`);
  return ok;
}

async function finish(code) {
  if (browser) await Promise.race([browser.close().catch(() => {}), sleep(3000)]);
  browser?.process()?.kill('SIGKILL');
  if (userDataDir) fs.rmSync(userDataDir, { recursive: true, force: true });
  const failed = results.filter((r) => !r.ok).length;
  if (code !== EXIT_SKIP) console.log(`view_test: ${results.length - failed} passed, ${failed} failed`);
  console.log(JSON.stringify(measurements));
  process.exit(code === 0 && failed > 0 ? 1 : code);
}

function parseArgs(argv) {
  const options = { seconds: 5, minRate: 4, maxLatencyMs: 250, latencyStat: 'max', maxLoadMs: 3000, viewport: '1280x800', chromium: process.env.CHROMIUM_PATH || '/usr/bin/chromium' };
  const names = { '--mode': 'mode', '--url': 'url', '--expect-points': 'expectPoints', '--screenshot': 'screenshot', '--seconds': 'seconds', '--min-rate': 'minRate', '--max-latency-ms': 'maxLatencyMs', '--latency-stat': 'latencyStat', '--max-load-ms': 'maxLoadMs', '--viewport': 'viewport', '--chromium': 'chromium' };
  const numeric = new Set(['expectPoints', 'seconds', 'minRate', 'maxLatencyMs', 'maxLoadMs']);
  for (let i = 0; i < argv.length; i += 2) {
    const name = names[argv[i]];
    if (!name || argv[i + 1] === undefined) throw new Error(`unknown or incomplete option ${argv[i]}`);
    options[name] = numeric.has(name) ? Number(argv[i + 1]) : argv[i + 1];
  }
  if (!['offline', 'live', 'bigmap'].includes(options.mode) || !options.url) throw new Error('need --mode offline|live|bigmap and --url');
  if (options.mode === 'bigmap' && !Number.isFinite(options.expectPoints)) throw new Error('bigmap needs --expect-points');
  return options;
}

function loadPuppeteer() {
  try {
    return createRequire(path.join(SCRIPT_DIR, '../../web/package.json'))('puppeteer-core');
  } catch {
    return null;
  }
}

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// ---- page helpers ----------------------------------------------------------------

// Pixels of a canvas element's screenshot that are neither the background
// nor the floor grid (nor a blend of the two): points, lines, image.
async function contentFraction(page, selector) {
  const element = await page.$(selector);
  if (!element) return { fraction: 0, pixels: null };
  const { width, height, rgba } = decodePng(Buffer.from(await element.screenshot({ type: 'png' })));
  let content = 0;
  for (let i = 0; i < width * height; ++i) {
    if (distanceToSegment([rgba[4 * i], rgba[4 * i + 1], rgba[4 * i + 2]], BACKGROUND, GRID) > 40) content++;
  }
  return { fraction: content / (width * height), pixels: rgba };
}

function distanceToSegment(p, a, b) {
  const ab = a.map((v, k) => b[k] - v);
  const f = Math.max(0, Math.min(1, ab.reduce((s, v, k) => s + v * (p[k] - a[k]), 0) / ab.reduce((s, v) => s + v * v, 0)));
  return Math.hypot(...p.map((v, k) => v - (a[k] + f * ab[k])));
}

function changedFraction(a, b) {
  if (!a || !b || a.length !== b.length) return 1;
  let changed = 0;
  for (let i = 0; i < a.length; i += 4) if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) > 30) changed++;
  return changed / (a.length / 4);
}

const viewState = (page) => page.evaluate(() => {
  const v = window.firebotView;
  return v && JSON.parse(JSON.stringify(v)); // functions dropped
});

const nextFrames = (page) => page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));

function percentile(values, q) {
  if (values.length === 0) return null;
  const sorted = [...values].sort((x, y) => x - y);
  return sorted[Math.min(sorted.length - 1, Math.ceil(q * sorted.length) - 1)];
}

// ---- the checks per mode -----------------------------------------------------------

async function checkOffline(page, options, state) {
  check('mode', state.mode === 'offline', `page says ${state.mode}`);
  measurements.loadMs = round(state.loadMs);
  if (Number.isFinite(options.expectPoints)) check('points', state.pointCount === options.expectPoints, `${state.pointCount} points drawn, expected ${options.expectPoints}`);
  else check('points', state.pointCount > 0, `${state.pointCount} points drawn`);
  check('trajectory', state.trajectoryPoses > 1, `${state.trajectoryPoses} poses`);
  await checkCanvases(page, ['map', 'plan']);
  await checkReplay(page, state);
}

async function checkCanvases(page, panels) {
  for (const panel of panels) {
    const { fraction } = await contentFraction(page, `#${panel} canvas`);
    measurements[`${panel}ContentFraction`] = round(fraction, 4);
    check(`${panel} drawn`, fraction >= 0.002, `${(100 * fraction).toFixed(2)} % of the ${panel} canvas shows content (needs 0.2 %)`);
  }
}

// Moves the slider to several times: the slider state must follow and the
// current pose (in the hooks and on the 3D canvas) must move.
async function checkReplay(page, state) {
  if (!check('time range', Array.isArray(state.timeRange) && state.timeRange[1] > state.timeRange[0], `replay over ${JSON.stringify(state.timeRange)}`)) return;
  const [t0, t1] = state.timeRange;
  const steps = [];
  let firstPixels = null;
  let lastPixels = null;
  for (const fraction of [0.1, 0.4, 0.7, 0.95]) {
    const t = t0 + fraction * (t1 - t0);
    await page.evaluate((time) => window.firebotView.setTime(time), t);
    await nextFrames(page);
    const now = await viewState(page);
    steps.push({ t, slider: now.slider, p: now.currentPose?.p });
    const { pixels } = await contentFraction(page, '#map canvas');
    firstPixels ??= pixels;
    lastPixels = pixels;
  }
  const followed = steps.every((s) => Math.abs(s.slider.t - s.t) < 1e-6);
  const advanced = steps.every((s, i) => i === 0 || s.slider.index > steps[i - 1].slider.index);
  const moved = steps.every((s, i) => i === 0 || (s.p && steps[i - 1].p && Math.hypot(...s.p.map((v, k) => v - steps[i - 1].p[k])) > 1e-3));
  check('slider', followed && advanced, steps.map((s) => `t ${s.t.toFixed(2)} -> index ${s.slider.index}`).join(', '));
  check('pose moves', moved, steps.map((s) => `[${s.p?.map((v) => v.toFixed(2)).join(', ')}]`).join(' '));
  const changed = changedFraction(firstPixels, lastPixels);
  measurements.replayChangedFraction = round(changed, 4);
  check('replay redraws', changed > 0.0005, `${(100 * changed).toFixed(2)} % of the map canvas changed between 10 % and 95 % of the run`);
}

async function checkLive(page, options, state) {
  check('mode', state.mode === 'live', `page says ${state.mode}`);
  await page.waitForFunction(() => window.firebotView.framesReceived > 0, { timeout: 10000 });
  const latencies = [];
  const start = Date.now();
  const first = await viewState(page);
  let seen = first.framesReceived;
  while (Date.now() - start < options.seconds * 1000) {
    await sleep(250);
    const now = await viewState(page);
    const fresh = Math.min(now.framesReceived - seen, now.latencies.length);
    latencies.push(...now.latencies.slice(now.latencies.length - fresh));
    seen = now.framesReceived;
  }
  const last = await viewState(page);
  const seconds = (Date.now() - start) / 1000;
  const rate = (last.framesReceived - first.framesReceived) / seconds;
  Object.assign(measurements, {
    framesReceived: last.framesReceived, rateHz: round(rate, 2), pageEventRateHz: last.eventRateHz,
    latencyMaxMs: round(Math.max(...latencies)), latencyP95Ms: round(percentile(latencies, 0.95)),
    latencyMedianMs: round(percentile(latencies, 0.5)), latencySamples: latencies.length, pointCount: last.pointCount, loadMs: round(last.loadMs),
  });
  check('event rate', rate >= options.minRate, `${rate.toFixed(2)} frames/s over ${seconds.toFixed(1)} s (page's own 2 s rate ${last.eventRateHz}), needs ${options.minRate}`);
  const stat = options.latencyStat === 'p95' ? measurements.latencyP95Ms : measurements.latencyMaxMs;
  check('latency', latencies.length > 0 && stat <= options.maxLatencyMs, `max ${measurements.latencyMaxMs} ms, p95 ${measurements.latencyP95Ms} ms, median ${measurements.latencyMedianMs} ms over ${latencies.length} frames; ${options.latencyStat} must be <= ${options.maxLatencyMs} ms`);
  check('connection', last.connection === 'connected', `indicator says ${last.connection}`);
  check('points', last.pointCount > 0, `${last.pointCount} points in the cloud`);
  check('trajectory', last.trajectoryPoses > 0, `${last.trajectoryPoses} poses`);
  await checkCanvases(page, ['map', 'video', 'plan']);
}

async function checkBigMap(page, options, state) {
  measurements.loadMs = round(state.loadMs);
  check('points', state.pointCount === options.expectPoints, `${state.pointCount} points drawn, expected ${options.expectPoints}`);
  check('load time', state.loadMs <= options.maxLoadMs, `map drawn ${Math.round(state.loadMs)} ms after the page started (limit ${options.maxLoadMs} ms)`);
  await checkCanvases(page, ['map']);
}

// ---- main ------------------------------------------------------------------------------

async function main() {
  let options;
  try {
    options = parseArgs(process.argv.slice(2));
  } catch (error) {
    console.error(`view_test: ${error.message}`);
    process.exit(2);
  }
  measurements.mode = options.mode;
  const puppeteer = loadPuppeteer();
  if (!puppeteer || !fs.existsSync(options.chromium)) {
    console.log(`SKIP view_test: ${puppeteer ? `no chromium at ${options.chromium}` : 'puppeteer-core is not installed (npm ci in web/)'}`);
    return finish(EXIT_SKIP);
  }
  setTimeout(() => { check('deadline', false, `the test ran past ${DEADLINE_MS / 1000} s`); finish(1); }, DEADLINE_MS);
  const [width, height] = options.viewport.split('x').map(Number);
  userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'firebot-view-test-'));
  browser = await puppeteer.launch({
    executablePath: options.chromium, headless: true, userDataDir, args: [...CHROMIUM_FLAGS, `--window-size=${width},${height}`],
    defaultViewport: { width, height }, timeout: 15000, protocolTimeout: 20000,
  });
  const page = await browser.newPage();
  const problems = watchForProblems(page);
  await page.goto(options.url, { waitUntil: 'domcontentloaded', timeout: 15000 });
  const readyTimeout = options.mode === 'bigmap' ? 30000 : 20000;
  const ready = await page.waitForFunction(() => window.firebotView?.ready || window.firebotView?.error, { timeout: readyTimeout }).then(() => true, () => false);
  const state = await viewState(page);
  if (!check('ready', ready && state?.ready === true, ready ? (state.error ? `the page failed: ${state.error}` : `first data drawn after ${Math.round(state.loadMs)} ms`) : `not ready within ${readyTimeout / 1000} s`)) {
    return finishWithProblems(problems, 1);
  }
  if (options.mode === 'offline') await checkOffline(page, options, state);
  if (options.mode === 'live') await checkLive(page, options, state);
  if (options.mode === 'bigmap') await checkBigMap(page, options, state);
  if (options.screenshot) {
    await page.screenshot({ path: options.screenshot });
    console.log(`screenshot: ${options.screenshot}`);
  }
  return finishWithProblems(problems, 0);
}

// Page errors and console errors fail the test; warnings are only shown.
function watchForProblems(page) {
  const problems = [];
  page.on('pageerror', (error) => problems.push(`page error: ${error.message}`));
  page.on('console', (message) => {
    if (message.type() === 'error') problems.push(`console error: ${message.text()}`);
    else if (message.type() === 'warn') console.log(`note: console warning: ${message.text()}`);
  });
  page.on('response', (response) => { if (response.status() >= 400) problems.push(`HTTP ${response.status()} for ${response.url()}`); });
  return problems;
}

function finishWithProblems(problems, code) {
  check('no page errors', problems.length === 0, problems.length ? problems.slice(0, 5).join(' | ') : 'no page errors, console errors or failed requests');
  return finish(code);
}

function round(value, digits = 1) {
  return Number.isFinite(value) ? Number(value.toFixed(digits)) : null;
}

main().catch((error) => {
  check('run', false, error.message);
  finish(1);
});
