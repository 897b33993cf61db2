// A population: its header, evolve / cancel with a progress bar, the fitness
// chart of every generation (live while it evolves), and its newest evaluated
// generation as a grid of animated figures, 12 a page, best first.
import {call, idOf, num, stream} from './api.js';
import {FitnessChart} from './chart.js';
import {GaitMapView} from './gait_map.js';
import {PathPad} from './path_pad.js';
import {act, field, genomeTile, h, hrefOf, metres, notice, pathError, showError} from './ui.js';

const PAGE_SIZE = 12;
const GRID_REFRESH_MS = 3000;
const CHART_REFRESH_MS = 1000;

function sleep(ms, signal) {
  return new Promise(resolve => {
    const timer = setTimeout(resolve, ms);
    signal.addEventListener('abort', () => { clearTimeout(timer); resolve(); }, {once: true});
  });
}

class PopulationPage {
  constructor(root, id, signal) {
    this.root = root;
    this.name = `populations/${id}`;
    this.signal = signal;
    this.population = null;
    this.shownGeneration = -1;
    this.pageTokens = [''];  // tokens of the pages seen, for Previous
    this.page = 0;
    this.lastGridRefresh = 0;
    this.lastChartRefresh = 0;
    this.wake = null;
  }

  async render() {
    const [population, species] = await Promise.all([
      call('GetPopulation', {name: this.name}, {signal: this.signal}),
      call('ListSpecies', {}, {signal: this.signal}),
    ]);
    this.population = population;
    const p = this.population;
    this.dims = ((species.species || []).find(s => s.name === p.species) || {
                  dims: 2
                }).dims;
    this.header = h('div', {class: 'page-header'});
    this.progress = h('progress', {id: 'progress', max: 1, value: 0, 'aria-label': 'evolution progress'});
    this.progressText = h('span', {id: 'progress-text', class: 'muted'});
    this.chartBox = h('div', {class: 'chart', id: 'chart'});
    this.grid = h('div', {class: 'grid', id: 'grid', 'aria-live': 'polite'});
    this.gridTitle = h('h2', {id: 'grid-title'}, 'Newest generation');
    this.pager = h('div', {class: 'pager'});
    this.root.append(this.header, this.controls(),
        h('div', {class: 'progress-row'}, this.progress, this.progressText),
        h('section', {'aria-labelledby': 'chart-title'},
          h('h2', {id: 'chart-title', class: 'visually-hidden'}, 'Fitness by generation'), this.chartBox),
        h('section', {'aria-labelledby': 'grid-title'}, this.gridTitle, this.grid, this.pager));
    this.gaitMap = new GaitMapView(p, this.signal);
    this.root.append(this.gaitMap.element);
    this.chart = new FitnessChart(this.chartBox, {
      width: Math.max(320, (this.chartBox.clientWidth || 900) - 20),
      unit: p.fitness === 'FOLLOW_PATH' ? 'standing heights' : 'm'
    });
    this.renderHeader(p);
    this.showProgress(null);
    await Promise.all([this.refreshChart(true), this.refreshGrid(true)]);
    await this.gaitMap.refresh().catch(() => {});
    this.watch();
  }

  renderHeader(p) {
    this.header.replaceChildren(
        h('h1', {}, p.displayName || p.name),
        h('p', {class: 'muted', id: 'population-facts'},
          `${p.name} · ${p.species} · ${p.size} per generation · seed ${
              p.seed} · `,
          `fitness ${String(p.fitness).toLowerCase().replace('_', ' ')} · `,
          `physics v${(p.settings && p.settings.physicsVersion) || 1} · owner ${
              p.owner || 'anonymous'} · `,
          `${String(p.visibility).toLowerCase()}`),
        p.fitness === 'FOLLOW_PATH' ? this.pathFigure(p) : null);
  }

  // The drawn path this population breeds towards, as it was drawn.
  pathFigure(p) {
    const dims = this.dims;
    const pad = new PathPad(dims, {readOnly: true, width: 360, height: 150});
    pad.show(p.fitnessPath);
    return h(
        'figure', {class: 'path-figure', id: 'fitness-path'}, pad.element,
        h('figcaption', {class: 'muted'},
          `the path the head should follow (${
              dims === 3 ? 'seen from above' :
                           'seen from the side'}, in standing heights` +
              `${
                  (p.fitnessPath.times || []).length ?
                      ', at the pace it was drawn' :
                      ', at an even pace'})`));
  }

  controls() {
    const count = h('input', {id: 'evolve-count', type: 'number', min: 1, max: 10000, value: 10});
    const evolve = h('button', {type: 'button', id: 'evolve'}, 'Evolve');
    const cancel = h('button', {type: 'button', id: 'cancel'}, 'Cancel');
    const session = h('button', {type: 'button', id: 'open-session'}, 'Open breeding session');
    const title = h('input', {id: 'publish-title', type: 'text', maxlength: 200, placeholder: 'a title'});
    const publish = h('button', {type: 'button', id: 'publish-best'}, 'Publish best');
    const branch = h('button', {type: 'button', id: 'branch-best'}, 'Branch from best');
    evolve.addEventListener('click', () => act(evolve, async () => {
      await call('Evolve', {population: this.name, generations: Number(count.value), detach: true});
      notice(`evolving ${count.value} more generations`);
      if (this.wake) this.wake();
    }));
    cancel.addEventListener('click', () => act(cancel, async () => {
      await call('CancelEvolution', {population: this.name});
      notice('cancelled: the generation being evaluated finishes');
    }));
    session.addEventListener('click', () => act(session, async () => {
      const s = await call('CreateSession', {population: this.name});
      location.hash = hrefOf(s.name);
    }));
    publish.addEventListener('click', () => act(publish, async () => {
      const best = await this.best();
      const entry = await call('Publish', {genome: best, title: title.value || `best of ${this.name}`});
      notice(`published ${best} as ${entry.name}`);
    }));
    branch.addEventListener('click', () => act(branch, async () => {
      const population = await call('Branch', {source: await this.best()});
      location.hash = hrefOf(population.name);
    }));
    return h('div', {class: 'controls', role: 'group', 'aria-label': 'population actions'},
        field('Generations', count), evolve, cancel, session,
        h('span', {class: 'spacer'}), field('Title', title), publish, branch);
  }

  async best() {
    const page = await call('ListGenomes', {population: this.name, order: 'BY_FITNESS', pageSize: 1});
    if (!page.genomes || !page.genomes.length) throw new Error('no evaluated genome yet');
    return page.genomes[0].name;
  }

  showProgress(progress) {
    const p = progress || {
      generation: this.population.generation, targetGeneration: this.population.targetGeneration,
      state: this.population.state, evaluated: this.population.latest?.evaluated,
      members: this.population.latest?.members,
    };
    const gen = num(p.generation), target = num(p.targetGeneration);
    const members = Math.max(1, num(p.members)), evaluated = num(p.evaluated);
    const start = this.runStart ?? gen;
    const span = Math.max(1, target - start);
    const done = p.state === 'IDLE' ? 1 : Math.min(1, (gen - start + evaluated / members) / (span + 1));
    this.progress.value = done;
    this.progress.setAttribute('aria-valuetext', `${Math.round(done * 100)} %`);
    this.progressText.textContent =
        `generation ${gen} of ${target} · ${evaluated}/${num(p.members)} ` +
        `evaluated · ${String(p.state).toLowerCase()}` +
        (num(p.evaluated) ? ` · best ${
                                this.population.fitness === 'FOLLOW_PATH' ?
                                    `path error ${pathError(p.bestFitness)}` :
                                    metres(p.bestFitness)}` :
                            '');
  }

  // Follows the population's evolution for as long as the page is shown:
  // WatchEvolution while it runs, a check every two seconds while idle.
  async watch() {
    while (!this.signal.aborted) {
      try {
        await stream('WatchEvolution', {population: this.name}, progress => {
          if (progress.state !== 'IDLE' && this.runStart === undefined) this.runStart = num(progress.generation);
          if (progress.state === 'IDLE') this.runStart = undefined;
          this.showProgress(progress);
          this.onProgress(progress);
        }, {signal: this.signal});
      } catch (e) {
        if (e.name === 'AbortError' || this.signal.aborted) return;
        showError(e);
        if (e.status === 'NOT_FOUND') return;
      }
      const before = this.gridSignature;
      await this.refreshGrid(false).catch(() => {});
      // The tail of the chart (the last generation it holds and any after it).
      await this.refreshChart(this.gridSignature !== before && this.chart.points() === 0).catch(() => {});
      await new Promise(resolve => {
        this.wake = resolve;
        sleep(2000, this.signal).then(resolve);
      });
      this.wake = null;
    }
  }

  onProgress(progress) {
    const now = performance.now();
    if (now - this.lastChartRefresh > CHART_REFRESH_MS) this.refreshChart(false).catch(() => {});
    const target = num(progress.evaluated) > 0 ? num(progress.generation) : num(progress.generation) - 1;
    if (target !== this.shownGeneration && now - this.lastGridRefresh > GRID_REFRESH_MS) {
      this.refreshGrid(true).catch(() => {});
    }
  }

  // Fetches the statistics of the generations from the last one held on
  // (it may have been incomplete), or all of them.
  async refreshChart(all) {
    this.lastChartRefresh = performance.now();
    let start = all ? 0 : Math.max(0, this.chart.lastGeneration());
    for (;;) {
      const response = await call('ListGenerationStats',
          {population: this.name, startGeneration: start}, {signal: this.signal});
      const stats = response.generations || [];
      this.chart.update(stats);
      const next = response.nextStartGeneration;
      if (!next || !stats.length || num(next) <= start) break;
      start = num(next);
    }
  }

  // Shows the newest generation that has evaluated members (page 1 when
  // `reset`), best first.
  async refreshGrid(reset) {
    this.lastGridRefresh = performance.now();
    const p = await call('GetPopulation', {name: this.name}, {signal: this.signal});
    this.population = p;
    const newest = num(p.generation);
    const generation = num(p.latest?.evaluated) > 0 || newest === 0 ? newest : newest - 1;
    // Redraw only when what the grid shows changed: replacing the tiles
    // restarts their animations.
    const signature = `${generation}:${num(p.latest?.evaluated)}`;
    if (signature === this.gridSignature && !reset) return;
    this.gridSignature = signature;
    if (this.gaitMap && this.gaitMap.map)
      this.gaitMap.refresh().catch(() => {});
    if (generation !== this.shownGeneration || reset) {
      this.shownGeneration = generation;
      this.pageTokens = [''];
      this.page = 0;
    }
    await this.showPage();
  }

  async showPage() {
    const token = this.pageTokens[this.page];
    const response = await call('ListGenomes', {
      population: this.name, generation: String(this.shownGeneration), order: 'BY_FITNESS',
      pageSize: PAGE_SIZE, pageToken: token,
    }, {signal: this.signal});
    const genomes = response.genomes || [];
    this.pageTokens[this.page + 1] = response.nextPageToken || '';
    this.gridTitle.textContent = `Generation ${this.shownGeneration}` +
        (this.page ? `, page ${this.page + 1}` : '') + ', best first';
    this.grid.dataset.generation = String(this.shownGeneration);
    this.grid.replaceChildren(...(genomes.length ? genomes.map(g => genomeTile(g)) :
        [h('p', {class: 'muted'}, 'No evaluated genome in this generation yet.')]));
    const prev = h('button', {type: 'button', disabled: this.page === 0}, 'Previous page');
    const next = h('button', {type: 'button', disabled: !response.nextPageToken}, 'Next page');
    prev.addEventListener('click', () => { this.page -= 1; act(prev, () => this.showPage()); });
    next.addEventListener('click', () => { this.page += 1; act(next, () => this.showPage()); });
    this.pager.replaceChildren(prev, h('span', {class: 'muted'},
        `${genomes.length} shown, ${this.shownMembers()} in this generation`), next);
  }

  // Members of the generation shown: the newest's count when it is the one
  // shown (a MAP-Elites generation also holds its elites), else the size.
  shownMembers() {
    const p = this.population;
    return this.shownGeneration === num(p.generation) && num(p.latest?.members) ?
        num(p.latest.members) : p.size;
  }
}

export async function renderPopulation(root, [id], signal) {
  const page = new PopulationPage(root, idOf(id), signal);
  await page.render();
}
