// Motion traces: fetched with GetTrace as compact display traces (a low frame
// rate, positions rounded to a millimetre), decoded into typed arrays and
// cached. A trace is replayed by evod from the genome, so any genome, evaluated
// or still pending, has one.
import {stream, num} from './api.js';

// Display traces: 20 frames per second and millimetres are plenty on screen
// (figures are drawn interpolated between frames).
export const TILE_FRAME_RATE = 20;
export const LARGE_FRAME_RATE = 30;
const RESOLUTION_M = 0.001;
const MAX_CACHED = 96;
// Browsers open at most 6 HTTP/1.1 connections to one origin, and a page
// keeps one for its watch stream: 5 traces load at once.
const MAX_CONCURRENT = 5;

const cache = new Map();  // key -> Promise<Trace>, in insertion (LRU) order
let running = 0;
const waiting = [];

// A decoded trace.
//   dims: 2 (x, y up) or 3 (x, y, z up); nodeCount; limbs: [[from, to], ...]
//   frameRate; frameCount; duration (s)
//   positions: Float32Array, frame-major: [(f * points + p) * dims + axis],
//     points = nodeCount + 1 (the last is the centre of mass)
//   metrics: as the header's; bytes: the JSON bytes received
export class Trace {
  constructor(header, frames, bytes) {
    this.genome = header.genome;
    this.dims = header.dims;
    this.nodeCount = header.nodeCount;
    this.points = this.nodeCount + 1;
    this.limbs = (header.limbs || []).map(l => [l.fromNode || 0, l.toNode || 0]);
    this.frameRate = header.frameRate;
    this.metrics = header.metrics || {};
    const stride = this.points * this.dims;
    let total = 0;
    for (const f of frames) total += (f.positions || []).length;
    this.positions = new Float32Array(total);
    let at = 0;
    for (const f of frames) {
      this.positions.set(f.positions || [], at);
      at += (f.positions || []).length;
    }
    this.frameCount = stride > 0 ? Math.floor(total / stride) : 0;
    this.duration = this.frameCount > 1 ? (this.frameCount - 1) / this.frameRate : 0;
    this.bytes = bytes;
    this.computeExtents();
  }

  // Coordinate `axis` of point `p` in frame `f`.
  at(f, p, axis) {
    return this.positions[(f * this.points + p) * this.dims + axis];
  }

  // The frame index and blend for time t (s), looping.
  frameAt(t) {
    if (this.frameCount < 2) return [0, 0, 0];
    const x = Math.max(0, Math.min(t, this.duration)) * this.frameRate;
    const f = Math.min(Math.floor(x), this.frameCount - 2);
    return [f, f + 1, x - f];
  }

  // Point p at time t, interpolated: [x, y] or [x, y, z].
  pointAt(t, p, out) {
    const [f0, f1, w] = this.frameAt(t);
    for (let a = 0; a < this.dims; ++a) {
      out[a] = this.at(f0, p, a) * (1 - w) + this.at(f1, p, a) * w;
    }
    return out;
  }

  // Size of the figure about its centre of mass, for a camera that fits it:
  // reach (m) is the farthest a node gets from the centre of mass, height the
  // highest any node gets; camX a smoothed centre-of-mass track to follow.
  computeExtents() {
    const com = this.nodeCount;
    let reach = 0.1, height = 0.1;
    const up = this.dims - 1;
    for (let f = 0; f < this.frameCount; ++f) {
      for (let p = 0; p < this.nodeCount; ++p) {
        let d2 = 0;
        for (let a = 0; a < this.dims; ++a) {
          const d = this.at(f, p, a) - this.at(f, com, a);
          d2 += d * d;
        }
        reach = Math.max(reach, Math.sqrt(d2));
        height = Math.max(height, this.at(f, p, up));
      }
    }
    this.reach = reach;
    this.height = height;
    // The camera's centre: the centre of mass averaged over a second, so the
    // view glides instead of jittering with every step.
    const half = Math.max(1, Math.round(this.frameRate / 2));
    this.camera = new Float32Array(this.frameCount * 2);
    for (let f = 0; f < this.frameCount; ++f) {
      let sx = 0, sy = 0, n = 0;
      for (let g = Math.max(0, f - half); g <= Math.min(this.frameCount - 1, f + half); ++g) {
        sx += this.at(g, com, 0);
        sy += this.dims === 3 ? this.at(g, com, 1) : 0;
        ++n;
      }
      this.camera[2 * f] = sx / n;
      this.camera[2 * f + 1] = sy / n;
    }
  }

  // The smoothed camera centre at time t: [x, y] (y is 0 in 2D).
  cameraAt(t) {
    const [f0, f1, w] = this.frameAt(t);
    return [
      this.camera[2 * f0] * (1 - w) + this.camera[2 * f1] * w,
      this.camera[2 * f0 + 1] * (1 - w) + this.camera[2 * f1 + 1] * w,
    ];
  }
}

async function fetchTrace(genome, frameRate, signal) {
  let header = null;
  const frames = [];
  let bytes = 0;
  await stream('GetTrace', {
    genome,
    frameRate,
    framesPerChunk: 1000,
    positionResolution: RESOLUTION_M,
  }, chunk => {
    bytes += JSON.stringify(chunk).length + 12;  // + {"result":}\n
    if (chunk.header) header = chunk.header;
    else if (chunk.frames) frames.push(chunk.frames);
  }, {signal});
  if (!header) throw new Error(`GetTrace ${genome}: no header`);
  header.frameRate = header.frameRate || frameRate;
  header.nodeCount = num(header.nodeCount);
  header.dims = num(header.dims);
  return new Trace(header, frames, bytes);
}

async function throttled(task) {
  if (running >= MAX_CONCURRENT) await new Promise(resolve => waiting.push(resolve));
  ++running;
  try {
    return await task();
  } finally {
    --running;
    const next = waiting.shift();
    if (next) next();
  }
}

// The display trace of `genome` ("genomes/12"), from the cache or evod.
export function loadTrace(genome, frameRate = TILE_FRAME_RATE) {
  const key = `${genome}@${frameRate}`;
  if (cache.has(key)) {
    const hit = cache.get(key);
    cache.delete(key);
    cache.set(key, hit);
    return hit;
  }
  const promise = throttled(() => fetchTrace(genome, frameRate));
  promise.catch(() => cache.delete(key));
  cache.set(key, promise);
  while (cache.size > MAX_CACHED) cache.delete(cache.keys().next().value);
  return promise;
}

// Forget every cached trace (after signing in as someone else).
export function clearTraces() {
  cache.clear();
}
