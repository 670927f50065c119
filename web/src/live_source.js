// The live data source: the server's event stream (/api/events, API.md).
// EventSource reconnects by itself after an error; the server then starts
// again with `info` and the full map (`reset: true`), so the page never has
// to repair a gap, only to say that it is reconnecting.

const EVENTS = ['info', 'frame', 'points', 'keyframes', 'end'];

// handlers: {info, frame, points, keyframes, end, connection(state)}
export function connectLive(handlers) {
  const source = new EventSource('/api/events');
  handlers.connection('connecting');
  source.onopen = () => handlers.connection('connected');
  source.onerror = () => handlers.connection(source.readyState === EventSource.CLOSED ? 'failed' : 'reconnecting');
  for (const name of EVENTS) {
    source.addEventListener(name, (event) => {
      let data;
      try {
        data = JSON.parse(event.data);
      } catch {
        console.warn(`live: a "${name}" event whose data is not JSON`);
        return;
      }
      handlers[name](data);
    });
  }
  return () => source.close();
}

// A live frame's pose in the page's form {t, p, q: [x, y, z, w]} (frames send q as [w, x, y, z]).
export function framePose(frame) {
  if (!frame.has_pose || !frame.p || !frame.q) return null;
  const [w, x, y, z] = frame.q;
  return { t: frame.t, p: frame.p, q: [x, y, z, w] };
}
