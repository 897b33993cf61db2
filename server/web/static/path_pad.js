// The FOLLOW_PATH fitness's drawing pad: the user draws, with the mouse or a
// finger, the path the figure's head should follow (docs/model.md 5.8).
// Lengths are in standing heights (the figure's height at the start).
//   2D: a side view, x forward and y up, the ground at the bottom.
//   3D: a top view of the ground, x forward and y to the left, plus one head
//       height for the whole path (a slider).
// The drawing's own timing is kept (a slow stroke asks for a slow head) unless
// "even pace" is ticked. PathPad.show() draws a stored path, read only.
import {h} from './ui.js';

const MAX_POINTS = 1000;  // FitnessPath allows 2 to 1000
const MIN_STEP = 0.04;    // standing heights between recorded points
const VIEW = {
  2: {x0: -0.5, x1: 8.5, y0: 0, y1: 3.2},
  3: {x0: -0.5, x1: 8.5, y0: -3, y1: 3}
};

function round(v) {
  return Math.round(v * 1000) / 1000;  // millimetres of a metre-tall figure
}

export class PathPad {
  // dims: 2 or 3. onChange(path or null) after every stroke and clear.
  constructor(
      dims,
      {onChange = () => {}, readOnly = false, width = 480, height = 200} = {}) {
    this.dims = dims;
    this.onChange = onChange;
    this.readOnly = readOnly;
    this.points = [];  // [{x, y, t}] in view units (standing heights), t ms
    this.canvas = h('canvas', {
      class: 'path-pad',
      width,
      height,
      'aria-label': dims === 3 ?
          'draw the path on the ground, seen from above' :
          'draw the head\'s path, seen from the side'
    });
    this.height = h('input', {
      type: 'range',
      min: 0.2,
      max: 2,
      step: 0.05,
      value: 1,
      'aria-label': 'head height'
    });
    this.heightText = h('span', {class: 'muted'}, '1.00');
    this.even = h('input', {type: 'checkbox', 'aria-label': 'even pace'});
    this.count = h('span', {class: 'muted path-count'}, 'draw a path');
    const clear = h('button', {type: 'button', class: 'link'}, 'clear');
    clear.addEventListener('click', () => {
      this.points = [];
      this.redraw();
      this.onChange(null);
    });
    this.height.addEventListener('input', () => {
      this.heightText.textContent = Number(this.height.value).toFixed(2);
      this.redraw();
      this.onChange(this.path());
    });
    this.even.addEventListener('change', () => this.onChange(this.path()));
    this.element =
        h('div', {class: 'path-pad-box'}, this.canvas,
          readOnly ? null :
                     h('div', {class: 'path-pad-controls'},
                       dims === 3 ? h('label', {}, 'head height ', this.height,
                                      ' ', this.heightText, ' ') :
                                    null,
                       h('label', {}, this.even, ' even pace'), ' ', clear, ' ',
                       this.count));
    if (!readOnly) this.listen();
    this.redraw();
  }

  // The view's mapping: standing heights to canvas pixels, the same scale on
  // both axes.
  frame() {
    const v = VIEW[this.dims];
    const w = this.canvas.width, hgt = this.canvas.height;
    const scale = Math.min(w / (v.x1 - v.x0), hgt / (v.y1 - v.y0));
    const toPx = (x, y) => [(x - v.x0) * scale, hgt - (y - v.y0) * scale];
    const fromPx = (px, py) => [px / scale + v.x0, (hgt - py) / scale + v.y0];
    return {v, scale, toPx, fromPx};
  }

  listen() {
    let drawing = false, start = 0;
    const at = event => {
      const r = this.canvas.getBoundingClientRect();
      const px = (event.clientX - r.left) * this.canvas.width / r.width;
      const py = (event.clientY - r.top) * this.canvas.height / r.height;
      const [x, y] = this.frame().fromPx(px, py);
      return {x: round(x), y: round(this.dims === 2 ? Math.max(0, y) : y)};
    };
    this.canvas.addEventListener('pointerdown', event => {
      event.preventDefault();
      this.canvas.setPointerCapture(event.pointerId);
      drawing = true;
      start = performance.now();
      this.points = [{...at(event), t: 0}];
      this.redraw();
    });
    this.canvas.addEventListener('pointermove', event => {
      if (!drawing || this.points.length >= MAX_POINTS) return;
      const p = at(event);
      const last = this.points[this.points.length - 1];
      if (Math.hypot(p.x - last.x, p.y - last.y) < MIN_STEP) return;
      this.points.push({...p, t: Math.round(performance.now() - start)});
      this.redraw();
    });
    const end = () => {
      if (!drawing) return;
      drawing = false;
      this.redraw();
      this.onChange(this.path());
    };
    this.canvas.addEventListener('pointerup', end);
    this.canvas.addEventListener('pointercancel', end);
  }

  // The FitnessPath in the API's JSON form, or null before a stroke of two
  // points. Times only when they rise (a stroke drawn in one instant has none).
  path() {
    if (this.points.length < 2) return null;
    const points = [];
    for (const p of this.points) {
      if (this.dims === 2)
        points.push(p.x, p.y);
      else
        points.push(p.x, p.y, Number(this.height.value));
    }
    const times = this.points.map(p => p.t);
    const timed = !this.even.checked && times[times.length - 1] > times[0];
    return timed ? {points, times} : {points};
  }

  // Shows a stored FitnessPath (read only pads).
  show(path) {
    const values = (path && path.points) || [];
    const times = (path && path.times) || [];
    this.points = [];
    for (let i = 0; i + this.dims <= values.length; i += this.dims) {
      this.points.push({
        x: Number(values[i]),
        y: Number(values[i + 1]),
        t: Number(times[i / this.dims] || 0)
      });
    }
    if (this.dims === 3 && values.length >= 3) this.height.value = values[2];
    this.redraw();
  }

  redraw() {
    const ctx = this.canvas.getContext('2d');
    const {v, scale, toPx} = this.frame();
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.fillStyle = '#f7f7f4';
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    // A grid of standing heights.
    ctx.strokeStyle = '#e0e0da';
    ctx.lineWidth = 1;
    for (let x = Math.ceil(v.x0); x <= v.x1; ++x) {
      const [px] = toPx(x, 0);
      ctx.beginPath();
      ctx.moveTo(px, 0);
      ctx.lineTo(px, this.canvas.height);
      ctx.stroke();
    }
    for (let y = Math.ceil(v.y0); y <= v.y1; ++y) {
      const [, py] = toPx(0, y);
      ctx.beginPath();
      ctx.moveTo(0, py);
      ctx.lineTo(this.canvas.width, py);
      ctx.stroke();
    }
    ctx.fillStyle = '#777';
    ctx.font = '11px sans-serif';
    if (this.dims === 2) {
      // The ground, and a figure's standing height at the start for scale.
      const [gx0, gy] = toPx(v.x0, 0), [gx1] = toPx(v.x1, 0);
      ctx.strokeStyle = '#8a7';
      ctx.lineWidth = 3;
      ctx.beginPath();
      ctx.moveTo(gx0, gy - 1);
      ctx.lineTo(gx1, gy - 1);
      ctx.stroke();
      const [fx, fy0] = toPx(0, 0), [, fy1] = toPx(0, 1);
      ctx.strokeStyle = '#bbb';
      ctx.lineWidth = 2;
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      ctx.moveTo(fx, fy0);
      ctx.lineTo(fx, fy1);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillText('1 standing height', fx + 4, fy1 + 12);
    } else {
      ctx.fillText(
          'seen from above: x forward, y left; 1 square = 1 standing height', 6,
          14);
    }
    if (this.points.length === 0) {
      ctx.fillText(
          this.readOnly ? 'no path' : 'draw here', this.canvas.width / 2 - 24,
          this.canvas.height / 2);
    } else {
      ctx.strokeStyle = '#c33';
      ctx.lineWidth = Math.max(2, scale * 0.05);
      ctx.lineJoin = 'round';
      ctx.beginPath();
      this.points.forEach((p, i) => {
        const [px, py] = toPx(p.x, p.y);
        if (i === 0)
          ctx.moveTo(px, py);
        else
          ctx.lineTo(px, py);
      });
      ctx.stroke();
      const [sx, sy] = toPx(this.points[0].x, this.points[0].y);
      ctx.fillStyle = '#c33';
      ctx.beginPath();
      ctx.arc(sx, sy, 4, 0, 2 * Math.PI);
      ctx.fill();
    }
    const n = this.points.length;
    this.count.textContent = n < 2 ?
        'draw a path' :
        `${n} points${n >= MAX_POINTS ? ' (the most)' : ''}`;
  }
}
