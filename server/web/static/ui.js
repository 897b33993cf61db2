// Small DOM helpers shared by the pages: an element builder, the error banner,
// formatting, and the animated figure tile.
import {animate} from './animator.js';
import {num} from './api.js';

// h('a', {href: '#/', class: 'x', onclick: f}, 'text', child, ...)
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === undefined || value === null || value === false) continue;
    if (key.startsWith('on') && typeof value === 'function') {
      el.addEventListener(key.slice(2), value);
    } else if (key === 'class') {
      el.className = value;
    } else if (key === 'dataset') {
      Object.assign(el.dataset, value);
    } else if (value === true) {
      el.setAttribute(key, '');
    } else {
      el.setAttribute(key, String(value));
    }
  }
  for (const child of children.flat()) {
    if (child === undefined || child === null || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

// Shows an error (an ApiError shows the server's status and message) in the
// page's alert banner until dismissed or replaced.
export function showError(error) {
  const banner = document.getElementById('alert');
  banner.replaceChildren(
      h('span', {class: 'alert-text'}, String(error && error.status ? error : error.message || error)),
      h('button', {type: 'button', class: 'link', 'aria-label': 'dismiss error',
                   onclick: () => clearError()}, '×'));
  banner.hidden = false;
}

export function clearError() {
  const banner = document.getElementById('alert');
  banner.hidden = true;
  banner.replaceChildren();
}

// Shows a short notice ("voted +1 on genomes/12") in the status line.
export function notice(text) {
  const line = document.getElementById('notice');
  line.textContent = text;
  clearTimeout(notice.timer);
  notice.timer = setTimeout(() => { line.textContent = ''; }, 4000);
}

// Runs an async action from a button: disables it meanwhile, shows errors.
export async function act(button, action) {
  if (button) button.disabled = true;
  try {
    clearError();
    return await action();
  } catch (e) {
    if (e.name !== 'AbortError') showError(e);
    return undefined;
  } finally {
    if (button) button.disabled = false;
  }
}

export function metres(value) {
  const v = Number(value || 0);
  return `${v.toFixed(Math.abs(v) >= 100 ? 1 : 2)} m`;
}

// FOLLOW_PATH's fitness is minus the head's mean distance from the path, in
// standing heights: shown as that distance.
export function pathError(fitness) {
  return `${(-Number(fitness || 0)).toFixed(3)} standing heights`;
}

// Whether a genome was scored against a drawn path (FOLLOW_PATH).
export function followsPath(genome) {
  return Boolean(genome.metrics && Number(genome.metrics.pathError));
}

export function fitnessLabel(genome) {
  if (genome.state === 'DONE' && followsPath(genome))
    return `path error ${pathError(genome.fitness)}`;
  if (genome.state === 'DONE') return `fitness ${metres(genome.fitness)}`;
  if (genome.state === 'FAILED') return 'failed';
  return genome.state === 'RUNNING' ? 'evaluating' : 'pending';
}

export function link(href, text, attrs = {}) {
  return h('a', {href, ...attrs}, text);
}

// "genomes/12" -> "#/genomes/12".
export function hrefOf(name) {
  return `#/${name}`;
}

// An animated tile for a genome: its figure, its name and fitness, linking to
// the genome's page; `extra` nodes (vote buttons, tallies) go below. The tile's
// aria-label starts with the genome's name.
export function genomeTile(genome, {caption, extra = [], label} = {}) {
  const name = genome.name;
  const canvas = h('canvas', {class: 'figure', width: 240, height: 150, 'aria-hidden': 'true'});
  const aria = label || `${name}, ${fitnessLabel(genome)}, generation ${num(genome.generation)}`;
  const tile = h('article', {class: 'tile', dataset: {genome: name}, 'aria-label': aria},
      h('a', {class: 'tile-link', href: hrefOf(name), 'aria-label': `open ${name}`},
        canvas,
        h('div', {class: 'tile-caption'},
          h('span', {class: 'tile-name'}, caption || name),
          h('span', {class: 'tile-fitness'}, fitnessLabel(genome)))),
      ...extra);
  animate(canvas, name).catch(() => {});
  return tile;
}

// A labelled form field.
export function field(labelText, input) {
  return h('label', {class: 'field'}, h('span', {}, labelText), input);
}
