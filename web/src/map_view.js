// The 3D map: point cloud, trajectory, keyframes, ground truth and the
// current camera, drawn with three.js. Renders on demand (after a change or
// a camera move), not every animation frame: the tablet runs on a battery.
// World frame (API.md): x right, y down, z forward, so the screen's "up" is -y.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { PointCloud, COLOUR_BY_HEIGHT } from './point_cloud.js';
import { GrowingPositions } from './growing_positions.js';
import { robustRange } from './colormap.js';

const COLOURS = { background: 0x0b0f14, trajectory: 0x38bdf8, groundTruth: 0xe5e7eb, keyframe: 0xa3e635, camera: 0x22ff88, grid: 0x334155 };
const WORLD_UP = new THREE.Vector3(0, -1, 0);
const HEIGHT_RECOLOUR_MS = 2000; // live points in height mode: refresh the ramp's range this often
const AUTO_FIT_MS = 1000;

export class MapView {
  constructor(container) {
    this.container = container;
    // No MSAA: the map is mostly 2-pixel points, and where WebGL runs in
    // software (SwiftShader on a laptop without a GPU driver) MSAA more than
    // doubles the time to draw a million of them.
    this.renderer = new THREE.WebGLRenderer({ antialias: false });
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio));
    this.renderer.setClearColor(COLOURS.background);
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(60, 1, 0.05, 2000);
    this.camera.up.copy(WORLD_UP);
    this.camera.position.set(0, -3, -5); // anywhere but the target, until fit() frames the content
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.requestRender());
    this.controls.addEventListener('start', () => { this.operatorMoved = true; });
    this.operatorMoved = false;
    this.fittedRadius = 0;
    this.lastAutoFit = -Infinity;
    this.follow = false;
    this.renderCallbacks = [];
    this.lastHeightRecolour = 0;
    this.addContent();
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    // Shader programs are compiled now, while the map still downloads, not
    // at its first draw (a few hundred ms where WebGL runs in software).
    this.renderer.compile(this.scene, this.camera);
  }

  addContent() {
    this.cloud = new PointCloud();
    this.trajectory = new GrowingPositions();
    this.groundTruth = new GrowingPositions();
    this.keyframes = new GrowingPositions(256);
    this.grid = new THREE.Group();
    this.cameraMarker = makeFrustum(COLOURS.camera);
    this.cameraMarker.visible = false;
    // Drawn in this order, so the estimated trajectory lies on top of its keyframes.
    const lines = [
      new THREE.Line(this.groundTruth.geometry, new THREE.LineBasicMaterial({ color: COLOURS.groundTruth, transparent: true, opacity: 0.6 })),
      new THREE.Points(this.keyframes.geometry, new THREE.PointsMaterial({ color: COLOURS.keyframe, size: 3, sizeAttenuation: false })),
      new THREE.Line(this.trajectory.geometry, new THREE.LineBasicMaterial({ color: COLOURS.trajectory })),
    ];
    // Growing geometries make any bounding sphere stale; nothing here is worth culling.
    for (const object of [this.cloud.object, ...lines]) object.frustumCulled = false;
    // The path and the camera stay visible through the walls: where the robot
    // went and where it is matter more to the operator than depth order.
    for (const object of [...lines, this.cameraMarker]) {
      object.material.depthTest = false;
      object.renderOrder = 1;
    }
    this.scene.add(this.grid, this.cloud.object, ...lines, this.cameraMarker);
  }

  // ---- content -----------------------------------------------------------------

  setPoints(positions, intensity) { this.cloud.setAll(positions, intensity); this.requestRender(); }
  clearPoints() { this.cloud.clear(); this.requestRender(); }

  updatePoints(upsert, remove) {
    this.cloud.remove(remove);
    this.cloud.upsert(upsert);
    const now = performance.now();
    if (this.cloud.colourMode === COLOUR_BY_HEIGHT && now - this.lastHeightRecolour > HEIGHT_RECOLOUR_MS) {
      this.lastHeightRecolour = now;
      this.cloud.recolourAll();
    }
    this.requestRender();
  }

  setColourMode(mode) { this.cloud.setColourMode(mode); this.requestRender(); }
  setTrajectory(poses) { this.trajectory.set(poses.map((pose) => pose.p)); this.requestRender(); }
  appendTrajectory(pose) { this.trajectory.push(pose.p); this.requestRender(); }
  showTrajectoryUpTo(n) { this.trajectory.showFirst(n); this.requestRender(); }
  showKeyframesUpTo(n) { this.keyframes.showFirst(n); this.requestRender(); }
  setGroundTruth(poses) { this.groundTruth.set(poses.map((pose) => pose.p)); this.requestRender(); }
  setKeyframes(positions) { this.keyframes.set(positions); this.requestRender(); }

  setCurrentPose(pose) {
    this.cameraMarker.visible = Boolean(pose);
    if (pose) {
      this.cameraMarker.position.fromArray(pose.p);
      this.cameraMarker.quaternion.fromArray(pose.q);
      if (this.follow) this.moveViewTo(this.cameraMarker.position);
    }
    this.requestRender();
  }

  // Keeps the viewing angle and distance, moves what the view orbits around.
  moveViewTo(point) {
    const shift = point.clone().sub(this.controls.target);
    this.controls.target.add(shift);
    this.camera.position.add(shift);
    this.controls.update();
  }

  // ---- view ----------------------------------------------------------------------

  // Live: refits (at most once a second) while the content outgrows the
  // view, until the operator takes the view over by moving it.
  autoFit() {
    const now = performance.now();
    if (this.operatorMoved || now - this.lastAutoFit < AUTO_FIT_MS) return;
    this.lastAutoFit = now;
    const radius = this.contentBox().getSize(new THREE.Vector3()).length() / 2;
    if (this.fittedRadius === 0 || radius > 1.5 * this.fittedRadius) this.fit();
  }

  // Frames the trajectory and the bulk of the points, seen from behind and
  // above the start (looking along +z), and lays a floor grid under them.
  fit() {
    const box = this.contentBox();
    if (box.isEmpty()) return;
    const centre = box.getCenter(new THREE.Vector3());
    const radius = Math.max(1, box.getSize(new THREE.Vector3()).length() / 2);
    this.fittedRadius = radius;
    const distance = radius / Math.tan(THREE.MathUtils.degToRad(this.camera.fov / 2));
    const direction = new THREE.Vector3(0, -0.9, -1).normalize(); // above (-y) and behind (-z)
    this.controls.target.copy(centre);
    this.camera.position.copy(centre).addScaledVector(direction, distance);
    this.camera.near = distance / 500;
    this.camera.far = distance * 20;
    this.camera.updateProjectionMatrix();
    this.controls.update();
    this.cameraMarker.scale.setScalar(THREE.MathUtils.clamp(radius * 0.04, 0.15, 3));
    this.layFloorGrid(box, radius);
    this.requestRender();
  }

  contentBox() {
    const box = new THREE.Box3();
    for (const line of [this.trajectory, this.groundTruth]) {
      for (let i = 0; i < line.count; ++i) box.expandByPoint(new THREE.Vector3().fromArray(line.array, 3 * i));
    }
    const cloud = this.cloud;
    if (cloud.count > 0) {
      // Percentiles, not min/max: a handful of far outliers must not shrink the map to a dot.
      const ranges = [0, 1, 2].map((k) => robustRange(cloud.count, (i) => cloud.positions[3 * i + k]));
      box.expandByPoint(new THREE.Vector3(ranges[0][0], ranges[1][0], ranges[2][0]));
      box.expandByPoint(new THREE.Vector3(ranges[0][1], ranges[1][1], ranges[2][1]));
    }
    return box;
  }

  // The floor is the largest y (y points down) of the content box.
  layFloorGrid(box, radius) {
    for (const old of this.grid.children) { old.geometry.dispose(); old.material.dispose(); }
    this.grid.clear();
    const step = niceStep(radius / 5);
    const size = step * Math.ceil((2.4 * radius) / step);
    const grid = new THREE.GridHelper(size, Math.round(size / step), COLOURS.grid, COLOURS.grid);
    const centre = box.getCenter(new THREE.Vector3());
    grid.position.set(centre.x, box.max.y, centre.z);
    this.grid.add(grid);
  }

  resize() {
    const { clientWidth: width, clientHeight: height } = this.container;
    if (width === 0 || height === 0) return;
    this.renderer.setSize(width, height, false);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.requestRender();
  }

  // ---- rendering -------------------------------------------------------------------

  // Calls back once after the next frame is drawn (the page's "ready" and load time).
  afterNextRender(callback) { this.renderCallbacks.push(callback); this.requestRender(); }

  requestRender() {
    if (this.renderPending) return;
    this.renderPending = true;
    requestAnimationFrame(() => this.render());
  }

  render() {
    this.renderPending = false;
    this.renderer.render(this.scene, this.camera);
    if (this.renderCallbacks.length === 0) return;
    // Reading one pixel waits for the GPU, so a load time includes the upload and draw.
    const gl = this.renderer.getContext();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
    const callbacks = this.renderCallbacks.splice(0);
    for (const callback of callbacks) callback();
  }
}

// A wire pyramid in the camera frame (apex at the centre, looking along +z,
// y down) with a tick on the top edge, so the roll can be read too.
function makeFrustum(colour) {
  const w = 0.6, h = 0.45, d = 1;
  const corners = [[-w, -h, d], [w, -h, d], [w, h, d], [-w, h, d]];
  const vertices = [];
  for (let i = 0; i < 4; ++i) vertices.push([0, 0, 0], corners[i], corners[i], corners[(i + 1) % 4]);
  vertices.push([-w / 2, -h, d], [0, -h * 1.6, d], [0, -h * 1.6, d], [w / 2, -h, d]);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(vertices.flat(), 3));
  return new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: colour }));
}

// 1, 2 or 5 times a power of ten, at least x.
export function niceStep(x) {
  const power = 10 ** Math.floor(Math.log10(x));
  return [1, 2, 5, 10].map((m) => m * power).find((s) => s >= x);
}
