// One requestAnimationFrame loop that draws every animated figure on the page.
// Tiles loop their trace forever; a tile whose canvas left the page is dropped.
// window.evoStudioStats counts drawn frames (the browser benchmark reads it).
import {drawFigure, drawMessage} from './draw.js';
import {loadTrace} from './trace.js';

const tiles = new Set();
let running = false;
const stats = {frames: 0, tilesDrawn: 0, traces: 0, traceBytes: 0};
window.evoStudioStats = stats;

function loop(now) {
  stats.frames += 1;
  for (const tile of tiles) {
    if (!tile.canvas.isConnected) {
      tiles.delete(tile);
      continue;
    }
    if (!tile.trace) continue;
    const t = ((now - tile.start) / 1000) % Math.max(tile.trace.duration, 0.001);
    drawFigure(tile.canvas, tile.trace, t, tile.opts);
    stats.tilesDrawn += 1;
  }
  if (tiles.size === 0) {
    running = false;
    return;
  }
  requestAnimationFrame(loop);
}

function ensureRunning() {
  if (!running) {
    running = true;
    requestAnimationFrame(loop);
  }
}

// Animates `genome`'s display trace in `canvas` from now on. Resolves with the
// trace once it is drawn (rejects when it cannot be loaded; the canvas then
// says why).
export async function animate(canvas, genome, opts = {}) {
  drawMessage(canvas, 'loading…');
  const tile = {canvas, trace: null, start: performance.now(), opts};
  tiles.add(tile);
  ensureRunning();
  try {
    tile.trace = await loadTrace(genome);
    tile.start = performance.now();
    stats.traces += 1;
    stats.traceBytes += tile.trace.bytes;
    canvas.dataset.ready = 'true';
    return tile.trace;
  } catch (e) {
    tiles.delete(tile);
    drawMessage(canvas, 'no trace');
    canvas.dataset.ready = 'error';
    canvas.title = String(e);
    throw e;
  }
}
