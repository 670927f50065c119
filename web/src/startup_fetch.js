// Starts the downloads the page needs first (/api/info and, offline, the
// run's files) the moment the page starts. index.html loads this module
// with `async` and it imports nothing, so it runs before three.js (2 MB of
// script) and the other modules have loaded, and a big map downloads
// meanwhile. main.js imports the same promises (one module instance per URL).

// The files the page reads from an offline run (API.md "Offline files").
export const RUN_FILES = ['map.ply', 'trajectory.tum', 'keyframes.tum', 'groundtruth.tum', 'slam.json', 'eval.json'];

export const infoPromise = fetch('/api/info').then((response) => {
  if (!response.ok) throw new Error(`/api/info: HTTP ${response.status}`);
  return response.json();
});

// Offline: name -> Promise<Response> for each of RUN_FILES the run has; live: null.
export const runFilesPromise = infoPromise.then((info) => {
  if (info.mode !== 'offline') return null;
  const present = RUN_FILES.filter((name) => (info.files || []).includes(name));
  return new Map(present.map((name) => [name, fetch(`/files/${encodeURIComponent(name)}`)]));
});
// main.js reports failures; this keeps an early one from also showing as "uncaught".
runFilesPromise.catch(() => {});
