// The top-down plan: the x-z plane, x to the right and z up the screen, with
// the map points, the trajectory and the current pose with its heading.
// It fits itself to the content and shows a metric scale bar. The points are
// rasterised into a cached layer (a million fillRect calls would take too
// long); moving the pose only redraws the lines on top of it.
import { THERMAL_LUT, lutIndex, robustRange } from './colormap.js';
import { trackCanvasSize } from './canvas_size.js';
import { niceStep } from './map_view.js';

const COLOURS = { background: '#0b0f14', trajectory: '#38bdf8', groundTruth: 'rgba(229,231,235,0.55)', keyframe: '#a3e635', pose: '#22ff88', text: '#cbd5e1' };
const MARGIN_PX = 24;
const POINTS_REDRAW_MS = 500; // live points arrive at 10 Hz; the plan needs far less

export class PlanView {
  constructor(canvas, readPoints) {
    this.canvas = canvas;
    this.context = canvas.getContext('2d');
    this.readPoints = readPoints; // () => ({positions, count, intensity})
    this.trajectory = [];
    this.visiblePoses = Infinity;
    this.groundTruth = [];
    this.keyframes = [];
    this.visibleKeyframes = Infinity;
    this.pose = null;
    this.view = null; // {cx, cz, scale px/m}
    this.layer = document.createElement('canvas');
    this.layerStale = true;
    this.lastLayerMs = 0;
    trackCanvasSize(canvas, () => { this.view = null; this.requestDraw(); });
  }

  pointsChanged() { this.layerStale = true; this.requestDraw(); }
  setTrajectory(poses) { this.trajectory = poses; this.requestDraw(); }
  appendTrajectory(pose) { this.trajectory.push(pose); this.requestDraw(); }
  showTrajectoryUpTo(n) { this.visiblePoses = n; this.requestDraw(); }
  showKeyframesUpTo(n) { this.visibleKeyframes = n; this.requestDraw(); }
  setGroundTruth(poses) { this.groundTruth = poses; this.requestDraw(); }
  setKeyframes(positions) { this.keyframes = positions; this.requestDraw(); }
  setCurrentPose(pose) { this.pose = pose; this.requestDraw(); }

  requestDraw() {
    if (this.drawPending) return;
    this.drawPending = true;
    requestAnimationFrame(() => { this.drawPending = false; this.draw(); });
  }

  draw() {
    const viewChanged = this.refit();
    const now = performance.now();
    if (viewChanged || (this.layerStale && now - this.lastLayerMs >= POINTS_REDRAW_MS)) {
      this.drawPointsLayer();
      this.lastLayerMs = now;
    } else if (this.layerStale && !this.layerTimer) {
      this.layerTimer = setTimeout(() => { this.layerTimer = null; this.requestDraw(); }, POINTS_REDRAW_MS);
    }
    const c = this.context;
    c.fillStyle = COLOURS.background;
    c.fillRect(0, 0, this.canvas.width, this.canvas.height);
    if (!this.view) return;
    c.drawImage(this.layer, 0, 0);
    this.drawPolyline(this.groundTruth, Infinity, COLOURS.groundTruth);
    this.drawKeyframes();
    this.drawPolyline(this.trajectory, this.visiblePoses, COLOURS.trajectory);
    if (this.pose) this.drawPose(this.pose);
    this.drawScaleBar();
  }

  // ---- fitting -------------------------------------------------------------------

  // Refits only when the content left the view or fills less than half of
  // it, so the live plan does not twitch with every new point. -> whether it did.
  refit() {
    const box = this.contentBox();
    if (!box) return false;
    const { width, height } = this.canvas;
    const scale = Math.min((width - 2 * MARGIN_PX) / (box.maxX - box.minX), (height - 2 * MARGIN_PX) / (box.maxZ - box.minZ));
    const fits = this.view && box.minX >= this.worldX(0) && box.maxX <= this.worldX(width)
      && box.minZ >= this.worldZ(height) && box.maxZ <= this.worldZ(0) && scale < 2 * this.view.scale;
    if (fits) return false;
    this.view = { cx: (box.minX + box.maxX) / 2, cz: (box.minZ + box.maxZ) / 2, scale };
    return true;
  }

  contentBox() {
    const box = { minX: Infinity, maxX: -Infinity, minZ: Infinity, maxZ: -Infinity };
    const include = (x, z) => {
      box.minX = Math.min(box.minX, x); box.maxX = Math.max(box.maxX, x);
      box.minZ = Math.min(box.minZ, z); box.maxZ = Math.max(box.maxZ, z);
    };
    for (const poses of [this.trajectory, this.groundTruth]) for (const { p } of poses) include(p[0], p[2]);
    const { positions, count } = this.readPoints();
    if (count > 0) {
      // Percentiles, not min/max: a few far outliers must not shrink the plan to a dot.
      const [x0, x1] = robustRange(count, (i) => positions[3 * i]);
      const [z0, z1] = robustRange(count, (i) => positions[3 * i + 2]);
      include(x0, z0); include(x1, z1);
    }
    if (box.minX > box.maxX) return null;
    // At least 2 m across, so a robot standing still does not zoom in forever.
    for (const [lo, hi] of [['minX', 'maxX'], ['minZ', 'maxZ']]) {
      const pad = Math.max(0, 2 - (box[hi] - box[lo])) / 2;
      box[lo] -= pad; box[hi] += pad;
    }
    return box;
  }

  screenX(x) { return this.canvas.width / 2 + (x - this.view.cx) * this.view.scale; }
  screenY(z) { return this.canvas.height / 2 - (z - this.view.cz) * this.view.scale; }
  worldX(px) { return this.view.cx + (px - this.canvas.width / 2) / this.view.scale; }
  worldZ(py) { return this.view.cz - (py - this.canvas.height / 2) / this.view.scale; }

  // ---- drawing -------------------------------------------------------------------

  drawPointsLayer() {
    this.layerStale = false;
    const { width, height } = this.canvas;
    this.layer.width = width;
    this.layer.height = height;
    if (!this.view) return;
    const { positions, intensity, count } = this.readPoints();
    const image = new ImageData(width, height);
    const pixels = new Uint32Array(image.data.buffer);
    const size = count < 50000 ? 2 : 1; // few points: bigger dots, or the plan looks empty
    for (let i = 0; i < count; ++i) {
      const px = Math.floor(this.screenX(positions[3 * i]));
      const py = Math.floor(this.screenY(positions[3 * i + 2]));
      if (px < 0 || py < 0 || px + size > width || py + size > height) continue;
      const k = 3 * lutIndex(intensity[i], 0, 255);
      // ImageData is RGBA in memory; on a little-endian host that is 0xAABBGGRR.
      const colour = (0xff << 24) | (THERMAL_LUT[k + 2] << 16) | (THERMAL_LUT[k + 1] << 8) | THERMAL_LUT[k];
      for (let dy = 0; dy < size; ++dy) pixels.fill(colour, (py + dy) * width + px, (py + dy) * width + px + size);
    }
    this.layer.getContext('2d').putImageData(image, 0, 0);
  }

  // The first `limit` poses as one line.
  drawPolyline(poses, limit, colour) {
    const n = Math.min(poses.length, limit);
    if (n < 2) return;
    const c = this.context;
    c.strokeStyle = colour;
    c.lineWidth = 2 * (window.devicePixelRatio || 1);
    c.beginPath();
    c.moveTo(this.screenX(poses[0].p[0]), this.screenY(poses[0].p[2]));
    for (let i = 1; i < n; ++i) c.lineTo(this.screenX(poses[i].p[0]), this.screenY(poses[i].p[2]));
    c.stroke();
  }

  drawKeyframes() {
    const c = this.context;
    const r = 1.5 * (window.devicePixelRatio || 1);
    c.fillStyle = COLOURS.keyframe;
    const n = Math.min(this.keyframes.length, this.visibleKeyframes);
    for (let i = 0; i < n; ++i) {
      const p = this.keyframes[i];
      c.fillRect(this.screenX(p[0]) - r, this.screenY(p[2]) - r, 2 * r, 2 * r);
    }
  }

  // A dot and an arrow along the camera's optical axis (its +z) projected on the plan.
  drawPose(pose) {
    const c = this.context;
    const ratio = window.devicePixelRatio || 1;
    const x = this.screenX(pose.p[0]);
    const y = this.screenY(pose.p[2]);
    const [fx, fz] = forwardOnPlan(pose.q);
    const length = 22 * ratio;
    const tipX = x + fx * length;
    const tipY = y - fz * length;
    c.strokeStyle = c.fillStyle = COLOURS.pose;
    c.lineWidth = 2.5 * ratio;
    c.beginPath(); c.arc(x, y, 5 * ratio, 0, 2 * Math.PI); c.fill();
    c.beginPath(); c.moveTo(x, y); c.lineTo(tipX, tipY); c.stroke();
    const angle = Math.atan2(tipY - y, tipX - x);
    c.beginPath();
    c.moveTo(tipX, tipY);
    c.lineTo(tipX - 9 * ratio * Math.cos(angle - 0.5), tipY - 9 * ratio * Math.sin(angle - 0.5));
    c.lineTo(tipX - 9 * ratio * Math.cos(angle + 0.5), tipY - 9 * ratio * Math.sin(angle + 0.5));
    c.closePath(); c.fill();
  }

  drawScaleBar() {
    const c = this.context;
    const ratio = window.devicePixelRatio || 1;
    const metres = niceStep(this.canvas.width / 5 / this.view.scale);
    const length = metres * this.view.scale;
    const x = 12 * ratio;
    const y = this.canvas.height - 12 * ratio;
    c.strokeStyle = c.fillStyle = COLOURS.text;
    c.lineWidth = 2 * ratio;
    c.beginPath();
    c.moveTo(x, y - 5 * ratio); c.lineTo(x, y); c.lineTo(x + length, y); c.lineTo(x + length, y - 5 * ratio);
    c.stroke();
    c.font = `${12 * ratio}px sans-serif`;
    c.fillText(`${metres} m`, x + length + 6 * ratio, y);
  }
}

// The camera's forward axis R * (0, 0, 1) from q = [x, y, z, w], as a unit (x, z) direction.
function forwardOnPlan([x, y, z, w]) {
  const fx = 2 * (x * z + w * y);
  const fz = 1 - 2 * (x * x + y * y);
  const norm = Math.hypot(fx, fz) || 1;
  return [fx / norm, fz / norm];
}
