// Entry point: asks the server which mode it serves (/api/info), builds the
// views and feeds them from the live event stream or the finished run's files.
import { MapView } from './map_view.js';
import { PlanView } from './plan_view.js';
import { VideoView } from './video_view.js';
import { StatusBar } from './status_bar.js';
import { Timeline } from './timeline.js';
import { connectLive, framePose } from './live_source.js';
import { infoPromise, runFilesPromise } from './startup_fetch.js';
import { loadOfflineRun } from './offline_source.js';
import { indexAtTime, nearestIndex } from './tum.js';
import { COLOUR_BY_HEIGHT, COLOUR_BY_THERMAL } from './point_cloud.js';
import { hooks, recordFrame, updateEventRate, markReady } from './view_hooks.js';

const status = new StatusBar(document.querySelector('#status'));

main().catch(fail);

async function main() {
  const info = await infoPromise;
  hooks.mode = info.mode;
  document.body.dataset.mode = info.mode;
  status.setRun(info);
  status.setConnection(info.mode === 'offline' ? 'offline' : 'connecting');
  // The files are parsed while the views are made (WebGL takes a while to start).
  const offlineRun = info.mode === 'offline' ? loadOfflineRun(await runFilesPromise) : null;
  const views = createViews();
  if (info.mode === 'live') startLive(views);
  else startOffline(views, await offlineRun);
}

function createViews() {
  const map = new MapView(document.querySelector('#map'));
  const plan = new PlanView(document.querySelector('#plan canvas'), () => map.cloud);
  const video = new VideoView(document.querySelector('#video canvas'));
  bindMapControls(map);
  return { map, plan, video };
}

function bindMapControls(map) {
  const colourButton = document.querySelector('#colour-mode');
  colourButton.addEventListener('click', () => {
    const byHeight = map.cloud.colourMode !== COLOUR_BY_HEIGHT;
    map.setColourMode(byHeight ? COLOUR_BY_HEIGHT : COLOUR_BY_THERMAL);
    colourButton.textContent = byHeight ? 'colour: height' : 'colour: thermal';
  });
  document.querySelector('#fit-view').addEventListener('click', () => map.fit());
  const follow = document.querySelector('#follow');
  follow.addEventListener('change', () => { map.follow = follow.checked; });
  map.follow = follow.checked;
}

// ---- live ----------------------------------------------------------------------

function startLive({ map, plan, video }) {
  const keyframes = new Map(); // id -> [x, y, z]
  let mapId = null;
  connectLive({
    info: (info) => status.setRun(info),
    connection: (state) => { hooks.connection = state; status.setConnection(state); },
    end: (end) => status.setCompleted(end.completed),
    points(message) {
      if (message.reset) map.clearPoints();
      map.updatePoints(message.upsert || [], message.remove || []);
      plan.pointsChanged();
      hooks.pointCount = map.cloud.count;
      status.setCounts({ points: map.cloud.count });
      showLiveContent(map);
    },
    keyframes(message) {
      if (message.reset) keyframes.clear();
      const list = message.list || [];
      for (let i = 0; i + 3 < list.length; i += 4) keyframes.set(list[i], [list[i + 1], list[i + 2], list[i + 3]]);
      const positions = [...keyframes.values()];
      map.setKeyframes(positions);
      plan.setKeyframes(positions);
    },
    frame(frame) {
      recordFrame(frame);
      status.showLiveFrame(frame, hooks.lastLatencyMs);
      video.showFrame(frame);
      // Poses of different maps are in different frames: one line would jump between them.
      if (frame.map_id !== mapId) {
        mapId = frame.map_id;
        map.setTrajectory([]);
        plan.setTrajectory([]);
        hooks.trajectoryPoses = 0;
      }
      const pose = framePose(frame);
      if (pose) {
        map.appendTrajectory(pose);
        plan.appendTrajectory(pose);
        hooks.trajectoryPoses++;
      }
      map.setCurrentPose(pose);
      plan.setCurrentPose(pose);
      hooks.currentPose = pose;
      showLiveContent(map);
    },
  });
  setInterval(updateEventRate, 500);
}

// Frames the view while the map is young (until the operator moves it) and
// marks the page ready after the first frame that shows data.
function showLiveContent(map) {
  map.autoFit();
  if (!hooks.ready) map.afterNextRender(markReady);
}

// ---- offline -------------------------------------------------------------------

function startOffline(views, run) {
  const { map, plan, video } = views;
  if (run.map) map.setPoints(run.map.positions, run.map.intensity);
  plan.pointsChanged();
  const keyframePositions = run.keyframes.map((pose) => pose.p);
  for (const view of [map, plan]) {
    view.setTrajectory(run.trajectory);
    view.setGroundTruth(run.groundTruth);
    view.setKeyframes(keyframePositions);
  }
  document.querySelector('#groundtruth-legend').hidden = run.groundTruth.length === 0;
  hooks.pointCount = map.cloud.count;
  hooks.trajectoryPoses = run.trajectory.length;
  showRunTotals(run);
  map.fit();
  if (run.trajectory.length > 0) startReplay(run, views);
  else video.showOfflineState(null);
  map.afterNextRender(markReady);
}

function showRunTotals(run) {
  const totals = run.slam?.totals || {};
  const loopClosing = run.slam?.loop_closing || {};
  status.setCounts({
    maps: totals.maps ?? (run.slam?.maps?.length),
    keyframes: totals.keyframes ?? run.keyframes.length,
    points: run.map?.count ?? totals.map_points ?? 0,
    loops: loopClosing.loops ?? '—',
    merges: loopClosing.merges ?? '—',
  });
  if (run.slam) status.setCompleted(run.slam.completed);
  status.setEval(run.evaluation);
}

// The slider replays the run: the pose at the slider's time, the trajectory
// up to it, and the state of the frame nearest to it.
function startReplay(run, { map, plan, video }) {
  const range = [run.trajectory[0].t, run.trajectory[run.trajectory.length - 1].t];
  hooks.timeRange = range;
  const showTime = (t) => {
    const index = indexAtTime(run.trajectory, t);
    const pose = run.trajectory[index];
    const keyframesSoFar = run.keyframes.length && run.keyframes[0].t <= t ? indexAtTime(run.keyframes, t) + 1 : 0;
    for (const view of [map, plan]) {
      view.showTrajectoryUpTo(index + 1);
      view.showKeyframesUpTo(keyframesSoFar);
      view.setCurrentPose(pose);
    }
    const frame = run.frames[nearestIndex(run.frames, t)] ?? null;
    status.showOfflineFrame(frame);
    video.showOfflineState(frame);
    hooks.slider = { t, index };
    hooks.currentPose = pose;
  };
  const timeline = new Timeline(document.querySelector('#timeline'), range, showTime);
  hooks.setTime = (t) => timeline.setTime(t);
  timeline.setTime(range[1]);
}

// ---- failure -------------------------------------------------------------------

function fail(error) {
  hooks.error = String(error?.message ?? error);
  const banner = document.querySelector('#error');
  banner.textContent = `The view could not start: ${hooks.error}`;
  banner.hidden = false;
  console.error(error);
}
