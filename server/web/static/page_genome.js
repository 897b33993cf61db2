// A genome: the figure large with a camera that follows it (side on for the
// planar species, a three.js scene for morph3d), play, pause, scrub, speed
// and a time readout; its genes and metrics; publish and branch; and its
// family tree, ancestors drawn as a graph of clickable thumbnails.
import {call, idOf, num} from './api.js';
import {draw2D, drawMessage} from './draw.js';
import {LARGE_FRAME_RATE, loadTrace} from './trace.js';
import {act, field, followsPath, genomeTile, h, hrefOf, metres, notice, pathError} from './ui.js';

const SPEEDS = [0.25, 0.5, 1, 2, 4];
const LINEAGE_DEPTH = 4;
const MAX_ANCESTORS = 30;

// Plays a trace in a view ({draw(t)}) with its controls.
class Player {
  constructor(trace, view, signal) {
    this.trace = trace;
    this.view = view;
    this.t = 0;
    this.speed = 1;
    this.playing = true;
    this.last = performance.now();
    this.signal = signal;
    this.play = h('button', {type: 'button', id: 'play', 'aria-label': 'pause'}, 'Pause');
    this.scrub = h('input', {type: 'range', id: 'scrub', min: 0, max: trace.duration, step: 0.01, value: 0,
                             'aria-label': 'time (s)'});
    this.speedSelect = h('select', {id: 'speed', 'aria-label': 'speed'},
        SPEEDS.map(s => h('option', {value: s, selected: s === 1}, `${s}×`)));
    this.readout = h('output', {id: 'time', 'aria-live': 'off'});
    this.play.addEventListener('click', () => this.toggle());
    this.scrub.addEventListener('input', () => { this.t = Number(this.scrub.value); this.playing = false; this.sync(); });
    this.speedSelect.addEventListener('change', () => { this.speed = Number(this.speedSelect.value); });
    requestAnimationFrame(now => this.frame(now));
  }

  controls() {
    return h('div', {class: 'player-controls', role: 'group', 'aria-label': 'playback'},
        this.play, this.scrub, this.readout, field('Speed', this.speedSelect));
  }

  toggle() {
    this.playing = !this.playing;
    if (this.playing && this.t >= this.trace.duration) this.t = 0;
    this.sync();
  }

  sync() {
    this.play.textContent = this.playing ? 'Pause' : 'Play';
    this.play.setAttribute('aria-label', this.playing ? 'pause' : 'play');
    this.scrub.value = String(this.t);
    this.readout.textContent = `t = ${this.t.toFixed(2)} s / ${this.trace.duration.toFixed(2)} s`;
    this.view.draw(this.t);
  }

  frame(now) {
    if (this.signal.aborted) return;
    const dt = Math.min(0.1, (now - this.last) / 1000);
    this.last = now;
    if (this.playing) {
      this.t += dt * this.speed;
      if (this.t > this.trace.duration) this.t = 0;
    }
    this.sync();
    requestAnimationFrame(next => this.frame(next));
  }
}

async function makeView(container, trace, signal) {
  if (trace.dims === 3) {
    const {View3D} = await import('./view3d.js');
    return new View3D(container, trace, signal);
  }
  const canvas = h('canvas', {class: 'large-figure', id: 'large-figure', width: 900, height: 420,
                              role: 'img', 'aria-label': `${trace.genome} in motion`});
  container.append(canvas);
  return {draw: t => draw2D(canvas, trace, t, {scale: 'large', trail: 2})};
}

function metricsTable(genome, trace) {
  const m = genome.metrics || trace.metrics || {};
  const rows = [
    ['state', String(genome.state).toLowerCase()],
    [
      'fitness',
      genome.state !== 'DONE' ?
          '—' :
          followsPath(genome) ?
          `${Number(genome.fitness).toFixed(4)} (path error ${
              pathError(genome.fitness)})` :
          metres(genome.fitness)
    ],
    ['displacement', metres(m.displacement)],
    ['distance', metres(m.distance)],
    ['mean head height', metres(m.headHeight)],
    ['steps', num(m.steps)],
    [
      'trace hash',
      m.traceHash ? BigInt(m.traceHash).toString(16).padStart(16, '0') : '—'
    ],
    ['origin', String(genome.origin).toLowerCase()],
    ['seed', genome.seed],
    ['creator', genome.creator || '—'],
    ['generation', num(genome.generation)],
    [
      'population', h('a', {href: hrefOf(genome.population)}, genome.population)
    ],
    [
      'parents',
      (genome.parents || []).length ?
          (genome.parents || [])
              .flatMap(
                  (p, i) => [i ? ', ' : '', h('a', {href: hrefOf(p)}, p)]) :
          '—'
    ],
  ];
  return h('table', {class: 'facts', id: 'metrics'}, h('caption', {}, 'Metrics'),
      h('tbody', {}, rows.map(([k, v]) => h('tr', {}, h('th', {scope: 'row'}, k), h('td', {}, v)))));
}

function genesTable(genome) {
  const genes = genome.genes || [];
  return h('section', {class: 'genes-box', 'aria-labelledby': 'genes-title'},
      h('h3', {id: 'genes-title'}, `Genes (${genes.length}, each in [0, 1])`),
      h('ol', {class: 'genes', id: 'genes', start: 0}, genes.map((g, i) => h('li', {},
          h('span', {class: 'gene-index'}, String(i)),
          h('span', {}, Number(g).toFixed(4)),
          h('span', {class: 'bar', dataset: {w: g}})))));
}

// The family tree: the genome and its ancestors in rows by generation (oldest
// on top), each a thumbnail that opens it, with a line from every child to
// each of its parents.
function lineageGraph(lineage) {
  const all = [lineage.genome, ...(lineage.ancestors || [])].slice(0, MAX_ANCESTORS + 1);
  const byGeneration = new Map();
  for (const g of all) {
    const key = `${g.population}:${num(g.generation)}`;
    if (!byGeneration.has(key)) byGeneration.set(key, []);
    byGeneration.get(key).push(g);
  }
  const rows = [...byGeneration.entries()].sort((a, b) =>
      idOf(a[1][0].population) - idOf(b[1][0].population) || num(a[1][0].generation) - num(b[1][0].generation));
  const svg = document.createElementNS('http://www.w3.org/2000/svg', 'svg');
  svg.setAttribute('class', 'edges');
  svg.setAttribute('aria-hidden', 'true');
  const graph = h('div', {class: 'lineage', id: 'lineage', role: 'group', 'aria-label': 'family tree'}, svg,
      ...rows.map(([key, genomes]) => h('div', {class: 'lineage-row'},
          h('span', {class: 'lineage-gen muted'}, `gen ${key.split(':')[1]}`),
          ...genomes.map(g => genomeTile(g, {caption: g.name})))));
  const drawEdges = () => {
    if (!graph.isConnected) return;
    const box = graph.getBoundingClientRect();
    svg.setAttribute('width', box.width);
    svg.setAttribute('height', box.height);
    svg.replaceChildren();
    const centre = name => {
      const el = graph.querySelector(`[data-genome="${name}"]`);
      if (!el) return null;
      const r = el.getBoundingClientRect();
      return [r.left - box.left + r.width / 2, r.top - box.top, r.bottom - box.top];
    };
    for (const g of all) {
      const child = centre(g.name);
      for (const parent of g.parents || []) {
        const p = centre(parent);
        if (!child || !p) continue;
        const line = document.createElementNS('http://www.w3.org/2000/svg', 'line');
        const [x1, y1] = p[1] < child[1] ? [p[0], p[2]] : [p[0], p[1]];
        const y2 = p[1] < child[1] ? child[1] : child[2];
        line.setAttribute('x1', x1); line.setAttribute('y1', y1);
        line.setAttribute('x2', child[0]); line.setAttribute('y2', y2);
        svg.append(line);
      }
    }
  };
  new ResizeObserver(drawEdges).observe(graph);
  return graph;
}

function actions(genome) {
  const title = h('input', {id: 'publish-title', type: 'text', maxlength: 200, placeholder: 'a title'});
  const publish = h('button', {type: 'button', id: 'publish'}, 'Publish');
  const branch = h('button', {type: 'button', id: 'branch'}, 'Branch a population from it');
  publish.addEventListener('click', () => act(publish, async () => {
    const entry = await call('Publish', {genome: genome.name, title: title.value || genome.name});
    notice(`published as ${entry.name}`);
  }));
  branch.addEventListener('click', () => act(branch, async () => {
    const population = await call('Branch', {source: genome.name});
    location.hash = hrefOf(population.name);
  }));
  // Clip a behaviour (Transplant, docs/model.md 6.8): this genome's body with
  // another genome's motor program, of any species; the child goes into this
  // genome's population and opens.
  const motor = h('input', {id: 'transplant-motor', type: 'text', placeholder: 'genomes/12',
                            autocomplete: 'off'});
  const transplant = h('button', {type: 'button', id: 'transplant'}, 'Give it that motor program');
  transplant.addEventListener('click', () => act(transplant, async () => {
    const text = motor.value.trim();
    const wanted = /^\d+$/.test(text) ? `genomes/${text}` : text;
    const made = await call('Transplant', {body: genome.name, motor: wanted});
    notice(`${made.child.name}: ${genome.name}'s body, ${wanted}'s motor program`);
    location.hash = hrefOf(made.child.name);
  }));
  return h('div', {class: 'controls', role: 'group', 'aria-label': 'genome actions'},
      field('Title', title), publish, branch,
      field('Motor program from', motor), transplant);
}

export async function renderGenome(root, [id], signal) {
  const name = `genomes/${idOf(id)}`;
  const genome = await call('GetGenome', {name}, {signal});
  const stage = h('div', {class: 'stage', id: 'stage'});
  root.append(
      h('h1', {}, genome.name, h('span', {class: 'muted'}, ` · ${genome.species} · ${
        genome.state === 'DONE' ? `fitness ${metres(genome.fitness)}` : String(genome.state).toLowerCase()}`)),
      stage);
  const trace = await loadTrace(name, LARGE_FRAME_RATE);
  const view = await makeView(stage, trace, signal);
  const player = new Player(trace, view, signal);
  stage.after(player.controls());
  root.append(actions(genome),
      h('div', {class: 'facts-row'}, metricsTable(genome, trace), genesTable(genome)));
  for (const bar of root.querySelectorAll('.bar')) bar.style.width = `${Number(bar.dataset.w) * 100}%`;
  const lineageBox = h('section', {'aria-labelledby': 'lineage-title'},
      h('h2', {id: 'lineage-title'}, 'Family tree'), h('p', {class: 'muted'}, 'loading…'));
  root.append(lineageBox);
  try {
    const lineage = await call('GetLineage', {genome: name, depth: LINEAGE_DEPTH}, {signal});
    lineageBox.lastChild.replaceWith(
        (lineage.ancestors || []).length ? lineageGraph(lineage) :
            h('p', {class: 'muted'}, 'No ancestors: a first-generation or submitted genome.'));
  } catch (e) {
    if (e.name !== 'AbortError') lineageBox.lastChild.textContent = String(e);
  }
  if (!trace.frameCount) drawMessage(stage.querySelector('canvas'), 'empty trace');
}
