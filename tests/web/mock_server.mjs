// A development stand-in for the C++ view server (web/API.md), plain node,
// no npm packages. It serves the page's static assets from web/ the way the
// C++ server maps them, and the API in either mode:
//   node tests/web/mock_server.mjs --offline RUN_DIR [--port 8090]
//   node tests/web/mock_server.mjs --live [--port 8090] [--rate 10] [--frames N]
// Options: --host H (default 127.0.0.1), --port 0 (any free port), --token T
// (then every request needs it, as on a non-loopback address), --web DIR.
// Prints "mock: listening on http://HOST:PORT/ (MODE)" once it accepts requests.
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { randomGenerator, wallPoint, poseAt, FIRE } from './synthetic_scene.mjs';
import { TINY_JPEG_BASE64, TINY_JPEG_WIDTH, TINY_JPEG_HEIGHT } from './tiny_jpeg.mjs';

const SCRIPT_DIR = path.dirname(fileURLToPath(import.meta.url));
const CONTENT_TYPES = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.css': 'text/css; charset=utf-8',
  '.json': 'application/json', '.tum': 'text/plain; charset=utf-8', '.ply': 'application/octet-stream',
  '.svg': 'image/svg+xml', '.png': 'image/png',
};

// ---- options -------------------------------------------------------------------

function parseOptions(argv) {
  const options = { host: '127.0.0.1', port: 8090, rate: 10, frames: Infinity, web: path.resolve(SCRIPT_DIR, '../../web') };
  for (let i = 0; i < argv.length; ++i) {
    const value = () => argv[++i];
    switch (argv[i]) {
      case '--offline': options.mode = 'offline'; options.runDir = value(); break;
      case '--live': options.mode = 'live'; break;
      case '--host': options.host = value(); break;
      case '--port': options.port = Number(value()); break;
      case '--rate': options.rate = Number(value()); break;
      case '--frames': options.frames = Number(value()); break;
      case '--token': options.token = value(); break;
      case '--web': options.web = path.resolve(value()); break;
      default: throw new Error(`unknown option ${argv[i]}`);
    }
  }
  if (!options.mode) throw new Error('give --offline RUN_DIR or --live');
  return options;
}

// ---- static assets (the C++ server embeds the same files) ------------------------

function staticFile(web, urlPath) {
  const three = path.join(web, 'node_modules/three');
  const fixed = {
    '/': path.join(web, 'index.html'),
    '/index.html': path.join(web, 'index.html'),
    '/vendor/three.module.js': path.join(three, 'build/three.module.js'),
    '/vendor/three.core.js': path.join(three, 'build/three.core.js'),
    '/vendor/OrbitControls.js': path.join(three, 'examples/jsm/controls/OrbitControls.js'),
  };
  if (fixed[urlPath]) return fixed[urlPath];
  const app = /^\/app\/([A-Za-z0-9_.-]+\.(js|css))$/.exec(urlPath);
  return app && !app[1].startsWith('.') ? path.join(web, 'src', app[1]) : null;
}

// ---- access (API.md "Access") -------------------------------------------------------

// -> whether the request may go on; answers 401 itself when not.
function checkToken(token, request, url, response) {
  if (!token) return true;
  const cookie = /(?:^|;\s*)firebot_token=([^;]*)/.exec(request.headers.cookie || '');
  const bearer = /^Bearer (.+)$/.exec(request.headers.authorization || '');
  const given = url.searchParams.get('token') ?? cookie?.[1] ?? bearer?.[1];
  if (given !== token) {
    response.writeHead(401, { 'Content-Type': 'text/plain' }).end('401: this view needs its token (?token=T)\n');
    return false;
  }
  if (url.searchParams.has('token')) {
    response.setHeader('Set-Cookie', `firebot_token=${token}; HttpOnly; SameSite=Strict; Path=/`);
  }
  return true;
}

// ---- offline -------------------------------------------------------------------

function offlineFiles(runDir) {
  return fs.readdirSync(runDir, { withFileTypes: true }).filter((e) => e.isFile()).map((e) => e.name).sort();
}

function offlineInfo(runDir) {
  const files = offlineFiles(runDir);
  let completed = null;
  if (files.includes('slam.json')) completed = JSON.parse(fs.readFileSync(path.join(runDir, 'slam.json'), 'utf8')).completed ?? null;
  return {
    mode: 'offline', version: '0.9.0-mock',
    run: { dataset: path.basename(path.resolve(runDir)), pipeline: 'mock', config: null, completed },
    image: { width: TINY_JPEG_WIDTH, height: TINY_JPEG_HEIGHT }, files,
  };
}

// ---- live ----------------------------------------------------------------------

// A synthetic SLAM run: the camera drives around the corridor; each tick
// adds map points ahead of it, drops the oldest past a cap, adds a keyframe
// every 10 ticks and "closes a loop" (moves everything, resets) every 45 s.
class LiveRun {
  constructor({ rate, frames }) {
    this.rate = rate;
    this.maxFrames = frames;
    this.random = randomGenerator(7);
    this.seq = 0;
    this.points = new Map(); // id -> [x, y, z, intensity]
    this.nextPointId = 0;
    this.keyframes = new Map(); // id -> [x, y, z]
    this.loops = 0;
    this.clients = new Set();
    this.ended = false;
    this.info = { mode: 'live', version: '0.9.0-mock', run: { dataset: 'synthetic corridor', pipeline: 'mock', config: null, completed: null }, image: { width: TINY_JPEG_WIDTH, height: TINY_JPEG_HEIGHT }, files: [] };
    this.timer = setInterval(() => this.tick(), 1000 / rate);
  }

  addClient(response) {
    response.writeHead(200, { 'Content-Type': 'text/event-stream', 'Cache-Control': 'no-cache', Connection: 'keep-alive' });
    response.write('retry: 1000\n\n');
    this.clients.add(response);
    response.on('close', () => this.clients.delete(response));
    send(response, 'info', this.info);
    send(response, 'points', { reset: true, map_id: 0, upsert: this.flatPoints([...this.points.keys()]), remove: [] });
    send(response, 'keyframes', { reset: true, map_id: 0, list: this.flatKeyframes() });
    if (this.ended) send(response, 'end', { completed: true });
  }

  broadcast(event, data) {
    for (const client of this.clients) send(client, event, data);
  }

  tick() {
    const seq = this.seq++;
    const t = seq / this.rate;
    const phi = (2 * Math.PI * t) / 90; // one lap in 90 s
    const state = this.stateAt(seq);
    const tracked_ms = Date.now() - 20 - 10 * this.random(); // as if the SLAM took ~25 ms
    if (state !== 'lost' && state !== 'not_initialised') this.growMap(phi);
    if (seq > 0 && seq % Math.round(45 * this.rate) === 0) this.closeLoop();
    if (seq % 10 === 0 && state === 'tracking') this.addKeyframe(seq, poseAt(phi).p);
    this.broadcast('frame', this.frame(seq, t, phi, state, tracked_ms));
    if (seq + 1 >= this.maxFrames) this.end();
  }

  stateAt(seq) {
    const cycle = seq % Math.round(60 * this.rate);
    if (seq < 10) return 'not_initialised';
    if (cycle >= 30 * this.rate && cycle < 31 * this.rate) return 'lost';
    if (cycle >= 31 * this.rate && cycle < 31.5 * this.rate) return 'relocalised';
    return 'tracking';
  }

  growMap(phi) {
    const upsert = [];
    for (let k = 0; k < 30; ++k) {
      const id = this.nextPointId++;
      this.points.set(id, wallPoint(this.random, phi + 0.05 + 0.3 * this.random()));
      upsert.push(id);
    }
    const remove = [];
    for (const id of this.points.keys()) {
      if (this.points.size - remove.length <= 20000) break;
      remove.push(id);
    }
    for (const id of remove) this.points.delete(id);
    this.broadcast('points', { reset: false, map_id: 0, upsert: this.flatPoints(upsert), remove });
  }

  addKeyframe(id, p) {
    this.keyframes.set(id, p);
    this.broadcast('keyframes', { reset: false, map_id: 0, list: [id, ...p.map(round)] });
  }

  // A loop closure moves every point and keyframe a little: the server resends all.
  closeLoop() {
    this.loops++;
    const shift = [0.05 * (this.random() - 0.5), 0, 0.05 * (this.random() - 0.5)];
    for (const p of [...this.points.values(), ...this.keyframes.values()]) for (let k = 0; k < 3; ++k) p[k] += shift[k];
    this.broadcast('points', { reset: true, map_id: 0, upsert: this.flatPoints([...this.points.keys()]), remove: [] });
    this.broadcast('keyframes', { reset: true, map_id: 0, list: this.flatKeyframes() });
  }

  frame(seq, t, phi, state, tracked_ms) {
    const pose = poseAt(phi);
    const hasPose = state !== 'lost' && state !== 'not_initialised';
    const fireDistance = Math.hypot(pose.p[0] - FIRE[0], pose.p[2] - FIRE[2]);
    const features = [];
    for (let k = 0; k < 60; ++k) features.push(Math.round(160 * this.random()), Math.round(128 * this.random()));
    const [qx, qy, qz, qw] = pose.q;
    return {
      seq, index: seq * 2, t: round(t), state, has_pose: hasPose,
      p: hasPose ? pose.p.map(round) : null, q: hasPose ? [qw, qx, qy, qz].map(round) : null,
      map_id: 0, tracked: hasPose ? 200 + Math.round(100 * this.random()) : 0, keypoints: 1400,
      keyframes: this.keyframes.size, maps: 1, loops: this.loops, merges: 0,
      frame_ms: 25, fps: 20, behind: 1, tracked_ms, sent_ms: Date.now(),
      width: TINY_JPEG_WIDTH, height: TINY_JPEG_HEIGHT, jpeg: TINY_JPEG_BASE64, features,
      hot_fraction: fireDistance < 4 ? round(0.05 * (1 - fireDistance / 4)) : 0,
    };
  }

  end() {
    clearInterval(this.timer);
    this.ended = true;
    this.info.run.completed = true;
    this.broadcast('end', { completed: true });
  }

  flatPoints(ids) {
    const flat = [];
    for (const id of ids) flat.push(id, ...this.points.get(id).map(round));
    return flat;
  }

  flatKeyframes() {
    const flat = [];
    for (const [id, p] of this.keyframes) flat.push(id, ...p.map(round));
    return flat;
  }
}

function send(response, event, data) {
  response.write(`event: ${event}\ndata: ${JSON.stringify(data)}\n\n`);
}

function round(v) {
  return Math.round(v * 1e4) / 1e4;
}

// ---- the server ------------------------------------------------------------------

function serveFile(response, file) {
  fs.readFile(file, (error, bytes) => {
    if (error) return notFound(response);
    response.writeHead(200, { 'Content-Type': CONTENT_TYPES[path.extname(file)] ?? 'application/octet-stream', 'Cache-Control': 'no-store' });
    response.end(bytes);
  });
}

function notFound(response) {
  response.writeHead(404, { 'Content-Type': 'text/plain' }).end('404: not found\n');
}

function json(response, data) {
  response.writeHead(200, { 'Content-Type': 'application/json', 'Cache-Control': 'no-store' }).end(JSON.stringify(data));
}

function handle(options, live, request, response) {
  const url = new URL(request.url, 'http://mock');
  if (request.method !== 'GET') return response.writeHead(405).end();
  if (!checkToken(options.token, request, url, response)) return;
  const info = live ? live.info : offlineInfo(options.runDir);
  if (url.pathname === '/api/info') return json(response, info);
  if (url.pathname === '/api/events') return live ? live.addClient(response) : notFound(response);
  const file = /^\/files\/([^/]+)$/.exec(url.pathname);
  if (file) {
    const name = decodeURIComponent(file[1]);
    if (!info.files.includes(name)) return notFound(response);
    return serveFile(response, path.join(options.runDir, name));
  }
  const asset = staticFile(options.web, url.pathname);
  return asset ? serveFile(response, asset) : notFound(response);
}

function main() {
  let options;
  try {
    options = parseOptions(process.argv.slice(2));
  } catch (error) {
    console.error(`mock: ${error.message}`);
    process.exit(2);
  }
  const live = options.mode === 'live' ? new LiveRun(options) : null;
  const server = http.createServer((request, response) => handle(options, live, request, response));
  server.listen(options.port, options.host, () => {
    console.log(`mock: listening on http://${options.host}:${server.address().port}/ (${options.mode})`);
  });
  // Stop accepting first, so a reconnecting EventSource cannot keep the server alive.
  const stop = () => {
    server.close(() => process.exit(0));
    server.closeAllConnections();
    setTimeout(() => process.exit(0), 1000).unref();
  };
  process.on('SIGINT', stop);
  process.on('SIGTERM', stop);
}

main();
