// Drawing a figure on a 2D canvas at one instant: planar species side on, and
// morph3d through a perspective projection with a ground grid and shadows
// (tiles; the large 3D view is view3d.js). The camera follows the smoothed
// centre of mass at a fixed scale, so motion reads as motion.

const COLORS = {
  sky: '#f7f9fc',
  ground: '#d9dee7',
  groundLine: '#6b7689',
  tick: '#8a93a3',
  label: '#4a5363',
  limb: '#1f2a3c',
  joint: '#1f2a3c',
  head: '#e4572e',
  com: '#2e86de',
  trail: 'rgba(46, 134, 222, 0.35)',
  shadow: 'rgba(20, 30, 45, 0.22)',
  grid: 'rgba(80, 90, 110, 0.28)',
};

// Resizes the canvas backing store to its CSS size times the pixel ratio;
// returns [width, height] in CSS pixels.
export function fitCanvas(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const w = canvas.clientWidth || canvas.width;
  const h = canvas.clientHeight || canvas.height;
  const bw = Math.max(1, Math.round(w * ratio)), bh = Math.max(1, Math.round(h * ratio));
  if (canvas.width !== bw || canvas.height !== bh) {
    canvas.width = bw;
    canvas.height = bh;
  }
  const ctx = canvas.getContext('2d');
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  return [w, h];
}

// Metre ticks: every 1 m, or every 0.5 / 2 / 5 m to keep labels apart.
function tickStep(pixelsPerMetre) {
  for (const step of [0.25, 0.5, 1, 2, 5, 10, 20]) {
    if (step * pixelsPerMetre >= 48) return step;
  }
  return 50;
}

function label(metres) {
  return `${Number.isInteger(metres) ? metres : metres.toFixed(2).replace(/0$/, '')} m`;
}

// A planar figure (dims 2) at time t. opts: {scale: 'tile' | 'large',
// trail: seconds of centre-of-mass trail}.
export function draw2D(canvas, trace, t, opts = {}) {
  const [w, h] = fitCanvas(canvas);
  const ctx = canvas.getContext('2d');
  const large = opts.scale === 'large';
  ctx.fillStyle = COLORS.sky;
  ctx.fillRect(0, 0, w, h);
  const groundY = h * (large ? 0.78 : 0.8);
  // Pixels per metre: the figure's reach and height fit with a margin.
  const s = Math.min(w * 0.32 / trace.reach, (groundY - 12) / (trace.height * 1.15 + 0.05));
  const [cx] = trace.cameraAt(t);
  const toX = x => w / 2 + (x - cx) * s;
  const toY = y => groundY - y * s;

  ctx.fillStyle = COLORS.ground;
  ctx.fillRect(0, groundY, w, h - groundY);
  ctx.strokeStyle = COLORS.groundLine;
  ctx.lineWidth = 1;
  ctx.beginPath();
  ctx.moveTo(0, groundY + 0.5);
  ctx.lineTo(w, groundY + 0.5);
  ctx.stroke();

  const step = tickStep(s);
  const first = Math.ceil((cx - w / 2 / s) / step) * step;
  ctx.fillStyle = COLORS.label;
  ctx.font = `${large ? 12 : 9}px system-ui, sans-serif`;
  ctx.textAlign = 'center';
  ctx.textBaseline = 'top';
  for (let m = first; toX(m) <= w; m += step) {
    const x = Math.round(toX(m)) + 0.5;
    ctx.strokeStyle = COLORS.tick;
    ctx.beginPath();
    ctx.moveTo(x, groundY);
    ctx.lineTo(x, groundY + (Math.abs(m % 1) < 1e-9 ? 7 : 4));
    ctx.stroke();
    if (large || Math.abs(m % (step * 2)) < 1e-9) {
      ctx.fillText(label(Math.round(m * 100) / 100), x, groundY + 9);
    }
  }

  const point = [0, 0];
  if (opts.trail) {
    ctx.strokeStyle = COLORS.trail;
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    const from = Math.max(0, t - opts.trail);
    for (let u = from; u <= t; u += 1 / trace.frameRate) {
      trace.pointAt(u, trace.nodeCount, point);
      if (u === from) ctx.moveTo(toX(point[0]), toY(point[1]));
      else ctx.lineTo(toX(point[0]), toY(point[1]));
    }
    ctx.stroke();
  }

  const xs = new Float32Array(trace.nodeCount), ys = new Float32Array(trace.nodeCount);
  for (let p = 0; p < trace.nodeCount; ++p) {
    trace.pointAt(t, p, point);
    xs[p] = toX(point[0]);
    ys[p] = toY(point[1]);
  }
  // Shadows on the ground, then the limbs.
  ctx.strokeStyle = COLORS.shadow;
  ctx.lineWidth = large ? 4 : 2.5;
  ctx.lineCap = 'round';
  ctx.beginPath();
  for (const [a, b] of trace.limbs) {
    ctx.moveTo(xs[a], groundY + 2);
    ctx.lineTo(xs[b], groundY + 2);
  }
  ctx.stroke();
  ctx.strokeStyle = COLORS.limb;
  ctx.lineWidth = Math.max(2, Math.min(large ? 7 : 4, s * 0.04));
  ctx.beginPath();
  for (const [a, b] of trace.limbs) {
    ctx.moveTo(xs[a], ys[a]);
    ctx.lineTo(xs[b], ys[b]);
  }
  ctx.stroke();
  drawNodes(ctx, xs, ys, trace.nodeCount, large ? 4 : 2.5);
  trace.pointAt(t, trace.nodeCount, point);
  drawCom(ctx, toX(point[0]), toY(point[1]), large ? 4 : 2.5);
}

function drawNodes(ctx, xs, ys, count, radius) {
  ctx.fillStyle = COLORS.joint;
  for (let p = 1; p < count; ++p) {
    ctx.beginPath();
    ctx.arc(xs[p], ys[p], radius, 0, 2 * Math.PI);
    ctx.fill();
  }
  ctx.fillStyle = COLORS.head;
  ctx.beginPath();
  ctx.arc(xs[0], ys[0], radius * 1.9, 0, 2 * Math.PI);
  ctx.fill();
}

function drawCom(ctx, x, y, radius) {
  ctx.strokeStyle = COLORS.com;
  ctx.lineWidth = 1.5;
  ctx.beginPath();
  ctx.arc(x, y, radius, 0, 2 * Math.PI);
  ctx.moveTo(x - radius * 1.8, y);
  ctx.lineTo(x + radius * 1.8, y);
  ctx.moveTo(x, y - radius * 1.8);
  ctx.lineTo(x, y + radius * 1.8);
  ctx.stroke();
}

// A perspective camera looking at `target` from azimuth az and elevation el
// (radians) at distance dist. view(p) gives camera coordinates [x, y, depth]
// of a world point; screen(c) the pixel of camera coordinates in front of the
// near plane.
const NEAR = 0.1;

function camera(w, h, target, az, el, dist) {
  const d = [-Math.cos(el) * Math.cos(az), -Math.cos(el) * Math.sin(az), -Math.sin(el)];
  const eye = [target[0] - d[0] * dist, target[1] - d[1] * dist, target[2] - d[2] * dist];
  // right = d x z_up, up = right x d.
  const rn = Math.hypot(d[0], d[1]) || 1;
  const r = [d[1] / rn, -d[0] / rn, 0];
  const u = [r[1] * d[2] - r[2] * d[1], r[2] * d[0] - r[0] * d[2], r[0] * d[1] - r[1] * d[0]];
  const focal = h * 1.5;
  const view = p => {
    const v = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
    return [v[0] * r[0] + v[1] * r[1] + v[2] * r[2],
            v[0] * u[0] + v[1] * u[1] + v[2] * u[2],
            v[0] * d[0] + v[1] * d[1] + v[2] * d[2]];
  };
  const screen = c => [w / 2 + focal * c[0] / c[2], h * 0.55 - focal * c[1] / c[2]];
  // The segment a-b clipped to the near plane, as two pixels, or null.
  const segment = (a, b) => {
    let ca = view(a), cb = view(b);
    if (ca[2] < NEAR && cb[2] < NEAR) return null;
    if (ca[2] < NEAR || cb[2] < NEAR) {
      const s = (NEAR - ca[2]) / (cb[2] - ca[2]);
      const cut = [ca[0] + s * (cb[0] - ca[0]), ca[1] + s * (cb[1] - ca[1]), NEAR];
      if (ca[2] < NEAR) ca = cut; else cb = cut;
    }
    return [screen(ca), screen(cb)];
  };
  const point = p => {
    const c = view(p);
    return c[2] < NEAR ? null : screen(c);
  };
  return {segment, point};
}

// A 3D figure (dims 3) at time t, projected: ground grid, shadows, limbs.
export function draw3D(canvas, trace, t, opts = {}) {
  const [w, h] = fitCanvas(canvas);
  const ctx = canvas.getContext('2d');
  ctx.fillStyle = COLORS.sky;
  ctx.fillRect(0, 0, w, h);
  const [cx, cy] = trace.cameraAt(t);
  const target = [cx, cy, trace.height * 0.3];
  const cam = camera(w, h, target, opts.azimuth ?? -1.1, opts.elevation ?? 0.45,
                     Math.max(1.4, trace.reach * 3.4));
  drawGrid(ctx, cam, cx, cy);
  const point = [0, 0, 0];
  const nodes = [], shadows = [];
  for (let p = 0; p < trace.nodeCount; ++p) {
    trace.pointAt(t, p, point);
    nodes.push(point.slice());
    shadows.push([point[0], point[1], 0]);
  }
  ctx.lineCap = 'round';
  ctx.strokeStyle = COLORS.shadow;
  ctx.lineWidth = 3;
  strokeLimbs(ctx, cam, trace.limbs, shadows);
  ctx.strokeStyle = COLORS.limb;
  ctx.lineWidth = 3.5;
  strokeLimbs(ctx, cam, trace.limbs, nodes);
  const screen = nodes.map(p => cam.point(p) || [-99, -99]);
  drawNodes(ctx, screen.map(s => s[0]), screen.map(s => s[1]), trace.nodeCount, 2.5);
}

function strokeLimbs(ctx, cam, limbs, pts) {
  ctx.beginPath();
  for (const [a, b] of limbs) {
    const s = cam.segment(pts[a], pts[b]);
    if (!s) continue;
    ctx.moveTo(s[0][0], s[0][1]);
    ctx.lineTo(s[1][0], s[1][1]);
  }
  ctx.stroke();
}

// Metre grid lines on the ground around the camera's target, labelled along x.
function drawGrid(ctx, cam, cx, cy) {
  const R = 4;
  const x0 = Math.round(cx) - R, y0 = Math.round(cy) - R;
  ctx.strokeStyle = COLORS.grid;
  ctx.lineWidth = 1;
  ctx.beginPath();
  for (let i = 0; i <= 2 * R; ++i) {
    for (const s of [cam.segment([x0 + i, y0, 0], [x0 + i, y0 + 2 * R, 0]),
                     cam.segment([x0, y0 + i, 0], [x0 + 2 * R, y0 + i, 0])]) {
      if (!s) continue;
      ctx.moveTo(s[0][0], s[0][1]);
      ctx.lineTo(s[1][0], s[1][1]);
    }
  }
  ctx.stroke();
  ctx.fillStyle = COLORS.label;
  ctx.font = '9px system-ui, sans-serif';
  ctx.textAlign = 'center';
  for (let i = 1; i < 2 * R; ++i) {
    const p = cam.point([x0 + i, y0 + R + 0.5, 0]);
    if (p) ctx.fillText(label(x0 + i), p[0], p[1]);
  }
}

// Either projection, by the trace's dims.
export function drawFigure(canvas, trace, t, opts) {
  if (trace.dims === 3) draw3D(canvas, trace, t, opts);
  else draw2D(canvas, trace, t, opts);
}

// A tile with no trace yet, or one that failed.
export function drawMessage(canvas, text) {
  const [w, h] = fitCanvas(canvas);
  const ctx = canvas.getContext('2d');
  ctx.fillStyle = COLORS.sky;
  ctx.fillRect(0, 0, w, h);
  ctx.fillStyle = COLORS.label;
  ctx.font = '12px system-ui, sans-serif';
  ctx.textAlign = 'center';
  ctx.textBaseline = 'middle';
  ctx.fillText(text, w / 2, h / 2);
}
