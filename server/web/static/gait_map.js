// The map of gaits (GetGaitMap, docs/model.md 6.9): a population's evaluated
// genomes in a grid by two measures, each occupied cell coloured by its best
// genome's fitness. Clicking a cell opens that genome; the cells are links
// below too, for the keyboard and screen readers. The measures are chosen
// from two menus; a MAP-Elites population's map starts on its own grid.
import {call, num} from './api.js';
import {h, hrefOf} from './ui.js';

const MEASURES = [
  ['MEASURE_DISPLACEMENT', 'displacement (m)'],
  ['MEASURE_DISTANCE', 'distance (m)'],
  ['MEASURE_HEAD_HEIGHT', 'head height (m)'],
  ['MEASURE_UPRIGHT_DISPLACEMENT', 'upright displacement (m)'],
  ['MEASURE_MOTOR_CLOCK', 'motor clock'],
];
const BINS = 10;  // per axis, unless the population's grid says otherwise
const CELL = 34, LEFT = 64, RIGHT = 26, BOTTOM = 40, TOP = 8;  // px

// Light yellow (worst) to dark blue (best): readable on the page background.
function colour(t) {
  const stops = [[255, 237, 160], [127, 205, 187], [44, 127, 184], [37, 52, 148]];
  const f = Math.min(0.999, Math.max(0, t)) * (stops.length - 1);
  const i = Math.floor(f), u = f - i;
  const c = stops[i].map((v, k) => Math.round(v + u * (stops[i + 1][k] - v)));
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}

function label(measure) {
  return (MEASURES.find(([m]) => m === measure) || [measure, measure])[1];
}

function menu(id, text, value) {
  const select = h('select', {'aria-label': text, id},
      MEASURES.map(([v, t]) => h('option', {value: v}, t)));
  select.value = value;
  return select;
}

export class GaitMapView {
  // population: a Population (its mapElites, when set, is its grid).
  constructor(population, signal) {
    this.population = population.name;
    this.grid = population.mapElites || null;
    this.signal = signal;
    this.xMenu = menu('map-x', 'map x measure', this.grid ? this.grid.x.measure : 'MEASURE_DISPLACEMENT');
    this.yMenu = menu('map-y', 'map y measure', this.grid ? this.grid.y.measure : 'MEASURE_HEAD_HEIGHT');
    this.canvas = h('canvas', {id: 'gait-map', class: 'gait-map', role: 'img',
                               width: LEFT + BINS * CELL + RIGHT, height: TOP + BINS * CELL + BOTTOM,
                               'aria-label': 'map of gaits: loading'});
    this.caption = h('p', {class: 'muted', id: 'gait-map-caption'});
    this.list = h('ul', {class: 'visually-hidden', id: 'gait-map-cells'});
    const intro = (this.grid ? 'This population breeds as a map of gaits (MAP-Elites): every ' +
        'generation keeps the best genome of each cell and breeds from them all. ' : '') +
        'Every evaluated genome is placed by two measures; each cell shows its best. ' +
        'Click a cell to open that genome.';
    this.element = h('section', {'aria-labelledby': 'map-title', class: 'map-section'},
        h('h2', {id: 'map-title'}, 'Map of gaits'),
        h('p', {class: 'muted'}, intro),
        h('div', {class: 'map-controls'},
          h('label', {}, 'x ', this.xMenu), ' ', h('label', {}, 'y ', this.yMenu)),
        this.canvas, this.caption, this.list);
    this.map = null;
    for (const m of [this.xMenu, this.yMenu]) m.addEventListener('change', () => this.refresh());
    this.canvas.addEventListener('click', event => this.open(this.cellAt(event)));
    this.canvas.addEventListener('mousemove', event => {
      const cell = this.cellAt(event);
      this.canvas.title = cell ?
          `${cell.bestGenome}: fitness ${Number(cell.bestFitness).toFixed(3)}, ${num(cell.count)} genomes` : '';
      this.canvas.style.cursor = cell ? 'pointer' : 'default';
    });
  }

  // An axis on the population's own grid asks for its measure only (the
  // server then uses the grid's range and bins); any other gets 10 bins over
  // the data's range.
  async refresh() {
    const axis = (select, own) => (own && own.measure === select.value ?
        {measure: select.value} : {measure: select.value, bins: BINS});
    this.map = await call('GetGaitMap', {
      population: this.population,
      x: axis(this.xMenu, this.grid && this.grid.x),
      y: axis(this.yMenu, this.grid && this.grid.y),
    }, {signal: this.signal});
    this.draw();
  }

  // The occupied cell under a mouse event, or null.
  cellAt(event) {
    if (!this.map) return null;
    const r = this.canvas.getBoundingClientRect();
    const px = (event.clientX - r.left) * this.canvas.width / r.width;
    const py = (event.clientY - r.top) * this.canvas.height / r.height;
    const x = Math.floor((px - LEFT) / CELL);
    const y = num(this.map.y.bins) - 1 - Math.floor((py - TOP) / CELL);
    return (this.map.cells || []).find(c => num(c.x) === x && num(c.y) === y) || null;
  }

  open(cell) {
    if (cell) location.hash = hrefOf(cell.bestGenome);
  }

  draw() {
    const map = this.map, cells = map.cells || [];
    const nx = num(map.x.bins), ny = num(map.y.bins);
    this.canvas.width = LEFT + nx * CELL + RIGHT;
    this.canvas.height = TOP + ny * CELL + BOTTOM;
    const ctx = this.canvas.getContext('2d');
    const fitness = cells.map(c => Number(c.bestFitness));
    const lo = Math.min(...fitness), hi = Math.max(...fitness);
    ctx.strokeStyle = '#e3e3de';
    for (let i = 0; i <= nx; ++i) {
      ctx.beginPath(); ctx.moveTo(LEFT + i * CELL, TOP); ctx.lineTo(LEFT + i * CELL, TOP + ny * CELL); ctx.stroke();
    }
    for (let i = 0; i <= ny; ++i) {
      ctx.beginPath(); ctx.moveTo(LEFT, TOP + i * CELL); ctx.lineTo(LEFT + nx * CELL, TOP + i * CELL); ctx.stroke();
    }
    for (const c of cells) {
      ctx.fillStyle = colour(hi > lo ? (Number(c.bestFitness) - lo) / (hi - lo) : 1);
      ctx.fillRect(LEFT + num(c.x) * CELL + 1, TOP + (ny - 1 - num(c.y)) * CELL + 1, CELL - 2, CELL - 2);
    }
    ctx.fillStyle = '#555';
    ctx.font = '11px sans-serif';
    ctx.textAlign = 'center';
    const fmt = v => Number(v).toFixed(Math.abs(Number(v)) >= 10 ? 1 : 2);
    ctx.fillText(fmt(map.x.min), LEFT, TOP + ny * CELL + 14);
    ctx.fillText(fmt(map.x.max), LEFT + nx * CELL, TOP + ny * CELL + 14);
    ctx.fillText(label(map.x.measure), LEFT + nx * CELL / 2, TOP + ny * CELL + 30);
    ctx.textAlign = 'right';
    ctx.fillText(fmt(map.y.max), LEFT - 4, TOP + 10);
    ctx.fillText(fmt(map.y.min), LEFT - 4, TOP + ny * CELL);
    ctx.save();
    ctx.translate(14, TOP + ny * CELL / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textAlign = 'center';
    ctx.fillText(label(map.y.measure), 0, 0);
    ctx.restore();
    const words = `x ${label(map.x.measure)} by y ${label(map.y.measure)}: ` +
        `${cells.length} of ${nx * ny} cells hold gaits, from ${num(map.genomes)} evaluated genomes` +
        (cells.length ? `; best fitness ${lo.toFixed(3)} to ${hi.toFixed(3)} (light to dark)` : '');
    this.caption.textContent = words;
    this.canvas.setAttribute('aria-label', `map of gaits: ${words}`);
    this.canvas.dataset.cells = String(cells.length);
    this.list.replaceChildren(...cells.map(c => h('li', {}, h('a', {href: hrefOf(c.bestGenome)},
        `cell ${num(c.x)}, ${num(c.y)}: ${c.bestGenome}, fitness ${Number(c.bestFitness).toFixed(3)}`))));
  }
}
