// The fitness chart: best, mean, median and the quartile band of every
// generation (ListGenerationStats), drawn with uPlot and grown in place as
// generations arrive.
import uPlot from '/static/vendor/uPlot.esm.js';
import {num} from './api.js';

const SERIES = [
  {label: 'best', key: 'bestFitness', stroke: '#e4572e', width: 2},
  {label: 'q3', key: 'q3Fitness', stroke: '#9bb7d4', width: 1},
  {label: 'median', key: 'medianFitness', stroke: '#2e86de', width: 1.5, dash: [4, 3]},
  {label: 'q1', key: 'q1Fitness', stroke: '#9bb7d4', width: 1},
  {label: 'mean', key: 'meanFitness', stroke: '#1f2a3c', width: 1.5},
];

// A chart in `container`; update(stats) merges per-generation statistics
// (entries replace those of the same generation). points() counts them.
// `unit`: what the fitness is measured in, "m" or, for FOLLOW_PATH (minus the
// path error), "standing heights".
export class FitnessChart {
  constructor(container, {width = 640, height = 260, unit = 'm'} = {}) {
    this.byGeneration = new Map();
    this.container = container;
    this.unit = unit;
    const opts = {
      width,
      height,
      title: `Fitness by generation (${unit})`,
      scales: {x: {time: false}},
      // Whole generations only on the x axis.
      axes: [
        {
          label: 'generation',
          incrs: [1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000],
          values: (_u, ticks) => ticks.map(t => String(t))
        },
        {label: `fitness (${unit})`}
      ],
      series: [
        {label: 'generation'},
        ...SERIES.map(s => ({
                        label: s.label,
                        stroke: s.stroke,
                        width: s.width,
                        dash: s.dash,
                        points: {show: false},
                        value: (_u, v) => (v == null ? '—' : v.toFixed(2)),
                      }))
      ],
      bands: [{series: [2, 4], fill: 'rgba(46, 134, 222, 0.12)'}],
      legend: {live: true},
    };
    this.plot = new uPlot(opts, this.data(), container);
    container.setAttribute('role', 'img');
    container.setAttribute('aria-label', 'fitness chart: no generations yet');
    // The newest generation's figures in words, whatever the cursor does.
    this.summary = document.createElement('p');
    this.summary.className = 'chart-summary';
    this.summary.id = 'chart-summary';
    container.after(this.summary);
    new ResizeObserver(() => {
      const width = Math.max(320, container.clientWidth - 20);
      if (Math.abs(width - this.plot.width) > 8) this.plot.setSize({width, height: this.plot.height});
    }).observe(container);
  }

  data() {
    const gens = [...this.byGeneration.keys()].sort((a, b) => a - b);
    const columns = [gens];
    for (const s of SERIES) {
      columns.push(gens.map(g => {
        const stat = this.byGeneration.get(g);
        return num(stat.evaluated) - num(stat.failed) > 0 ? Number(stat[s.key] || 0) : null;
      }));
    }
    return columns;
  }

  // Largest generation held, or -1.
  lastGeneration() {
    let last = -1;
    for (const g of this.byGeneration.keys()) last = Math.max(last, g);
    return last;
  }

  points() {
    return this.byGeneration.size;
  }

  update(stats) {
    for (const stat of stats) this.byGeneration.set(num(stat.generation), stat);
    this.plot.setData(this.data());
    const last = this.byGeneration.get(this.lastGeneration());
    const m = key =>
        `${Number(last?.[key] || 0).toFixed(this.unit === 'm' ? 2 : 3)} ${
            this.unit}`;
    const words = last ? `generation ${num(last.generation)}: best ${m('bestFitness')}, ` +
        `quartiles ${m('q1Fitness')} / ${m('medianFitness')} / ${m('q3Fitness')}, ` +
        `mean ${m('meanFitness')}, worst ${m('worstFitness')} ` +
        `(${num(last.evaluated)} of ${num(last.members)} evaluated)` : 'no generations yet';
    this.container.setAttribute('aria-label', `fitness chart of ${this.points()} generations; ${words}`);
    this.summary.textContent = words;
    this.container.dataset.points = String(this.points());
  }

}
