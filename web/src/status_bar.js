// The status bar: connection, tracking state, map counts, speed, latency and
// the hot fraction. The hot fraction is highlighted whenever it is above
// zero: for a firefighter the hot regions are the fire.

// Tracking state -> CSS class (colour): good, warning, bad or idle.
const STATE_CLASS = {
  tracking: 'good', relocalised: 'warn', new_map: 'warn', bridged: 'warn',
  frozen: 'warn', lost: 'bad', not_initialised: 'idle', dropped: 'idle',
};
const CONNECTION_TEXT = { connecting: 'connecting…', connected: 'live', reconnecting: 'reconnecting…', offline: 'offline replay', failed: 'no server' };
const CONNECTION_CLASS = { connecting: 'idle', connected: 'good', reconnecting: 'bad', offline: 'idle', failed: 'bad' };

export class StatusBar {
  constructor(root) {
    this.fields = {};
    for (const element of root.querySelectorAll('[data-field]')) this.fields[element.dataset.field] = element;
  }

  set(field, text, className = '') {
    const element = this.fields[field];
    if (!element) return;
    element.textContent = text;
    element.className = className;
  }

  setConnection(state) {
    this.set('connection', CONNECTION_TEXT[state] ?? state, `badge ${CONNECTION_CLASS[state] ?? 'idle'}`);
  }

  setRun(info) {
    const run = info.run || {};
    this.set('run', [run.dataset, run.pipeline].filter(Boolean).join(' · ') || '—');
    this.setCompleted(run.completed);
  }

  setCompleted(completed) {
    const text = completed === true ? 'finished' : completed === false ? 'incomplete' : '';
    this.set('completed', text, completed === false ? 'warn-text' : '');
  }

  setState(state) {
    this.set('state', (state ?? '—').replace('_', ' '), `badge ${STATE_CLASS[state] ?? 'idle'}`);
  }

  setCounts({ maps, keyframes, points, loops, merges }) {
    if (maps !== undefined) this.set('maps', String(maps));
    if (keyframes !== undefined) this.set('keyframes', String(keyframes));
    if (points !== undefined) this.set('points', points.toLocaleString('en'));
    if (loops !== undefined) this.set('loops', String(loops));
    if (merges !== undefined) this.set('merges', String(merges));
  }

  // A live `frame` event, with its latency (ms from the SLAM finishing it to now).
  showLiveFrame(frame, latencyMs) {
    this.setState(frame.state);
    this.set('frame', frameText(frame.index, frame.t, frame.map_id));
    this.setCounts({ maps: frame.maps, keyframes: frame.keyframes, loops: frame.loops, merges: frame.merges });
    this.set('fps', frame.fps !== undefined ? frame.fps.toFixed(1) : '—');
    this.set('behind', String(frame.behind ?? '—'), frame.behind > 5 ? 'warn-text' : '');
    this.set('latency', `${Math.round(latencyMs)} ms`, latencyMs > 500 ? 'warn-text' : '');
    this.setHot(frame.hot_fraction);
  }

  // An offline replay's frame from slam.json `frames`.
  showOfflineFrame(frame) {
    this.setState(frame?.state);
    this.set('frame', frame ? frameText(frame.index, frame.t, frame.map) : '—');
  }

  setHot(fraction) {
    if (fraction === undefined || fraction === null) return this.set('hot', '—');
    const text = `${(100 * fraction).toFixed(1)} %`;
    this.set('hot', fraction > 0 ? `HOT ${text}` : text, fraction > 0 ? 'badge hot' : '');
  }

  // eval.json: the ATE RMSE (in `ate.rmse`; `ate_rmse_m` as API.md names it) and its share of the path.
  setEval(evaluation) {
    if (!evaluation) return;
    const rmse = evaluation.ate_rmse_m ?? evaluation.ate?.rmse;
    const percent = evaluation.ate_percent_of_path;
    const parts = [];
    if (Number.isFinite(rmse)) parts.push(`${rmse.toFixed(3)} m`);
    if (Number.isFinite(percent)) parts.push(`${percent.toFixed(2)} % of path`);
    this.set('ate', parts.join(', ') || '—');
  }
}

function frameText(index, t, mapId) {
  const parts = [`#${index}`, `t ${Number(t).toFixed(2)} s`];
  if (mapId !== undefined && mapId !== null) parts.push(`map ${mapId}`);
  return parts.join(' · ');
}
