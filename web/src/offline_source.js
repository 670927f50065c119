// The offline data source: the files of a finished run (/files/<name>),
// whose downloads startup_fetch.js started. A file the run did not write is
// simply absent.
import { readPlyResponse } from './ply.js';
import { parseTum } from './tum.js';

// files: name -> Promise<Response>.
// -> {map, trajectory, keyframes, groundTruth, slam, evaluation, frames}
export async function loadOfflineRun(files) {
  // read(response) -> the file's content, parsed.
  const load = async (name, read) => {
    if (!files.has(name)) return null;
    const response = await files.get(name);
    if (!response.ok) throw new Error(`/files/${name}: HTTP ${response.status}`);
    return read(response);
  };
  const tum = async (response, name) => parseTum(await response.text(), name);
  const [map, trajectory, keyframes, groundTruth, slam, evaluation] = await Promise.all([
    load('map.ply', readPlyResponse),
    load('trajectory.tum', (r) => tum(r, 'trajectory.tum')),
    load('keyframes.tum', (r) => tum(r, 'keyframes.tum')),
    load('groundtruth.tum', (r) => tum(r, 'groundtruth.tum')),
    load('slam.json', (r) => r.json()),
    load('eval.json', (r) => r.json()),
  ]);
  const frames = (slam?.frames || []).slice().sort((a, b) => a.t - b.t);
  return { map, trajectory: trajectory ?? [], keyframes: keyframes ?? [], groundTruth: groundTruth ?? [], slam, evaluation, frames };
}
