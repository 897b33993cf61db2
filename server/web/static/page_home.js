// Home: the populations the caller can read, its breeding sessions and the
// public gallery, each population and entry with an animated thumbnail of its
// best figure; forms to start a population and to join a session by code.
import {call, num} from './api.js';
import {PathPad} from './path_pad.js';
import {act, field, genomeTile, h, hrefOf, metres, notice, pathError} from './ui.js';

// The best genome to show for a population: its newest generation's best, or
// the best evaluated genome of any generation while the newest is running.
async function bestGenomeOf(population, signal) {
  if (population.latest && population.latest.bestGenome) {
    return call('GetGenome', {name: population.latest.bestGenome}, {signal});
  }
  const page = await call('ListGenomes', {population: population.name, order: 'BY_FITNESS',
                                         pageSize: 1}, {signal});
  return page.genomes && page.genomes[0];
}

function populationCard(population, signal) {
  const holder = h('div', {class: 'thumb-holder'});
  const title = population.displayName || population.name;
  const card = h(
      'li', {class: 'card population-card'}, holder,
      h('h3', {}, h('a', {href: hrefOf(population.name)}, title)),
      h('p', {class: 'muted'},
        `${population.name} · ${population.species} · generation ${
            num(population.generation)}`,
        ` · ${population.state.toLowerCase()} · ${
            population.visibility.toLowerCase()}`),
      population.latest && num(population.latest.evaluated) > 0 ?
          h('p', {},
            population.fitness === 'FOLLOW_PATH' ?
                `best path error ${pathError(population.latest.bestFitness)}` :
                `best ${metres(population.latest.bestFitness)}, mean ${
                    metres(population.latest.meanFitness)}`) :
          null);
  bestGenomeOf(population, signal).then(genome => {
    if (genome) holder.replaceChildren(genomeTile(genome, {caption: `best: ${genome.name}`}));
    else holder.replaceChildren(h('p', {class: 'muted empty-thumb'}, 'not evaluated yet'));
  }).catch(() => holder.replaceChildren(h('p', {class: 'muted empty-thumb'}, 'no thumbnail')));
  return card;
}

function galleryCard(entry) {
  return h('li', {class: 'card gallery-card'},
      genomeTile(entry.genome, {caption: entry.genome.name}),
      h('h3', {}, entry.title),
      h('p', {class: 'muted'}, `${entry.name} · ${entry.species} · by ${entry.publisher || 'anonymous'}`));
}

const FITNESS = [
  ['DISPLACEMENT', 'walk forward'],
  ['UPRIGHT_DISPLACEMENT', 'walk forward, head up'],
  ['DISTANCE', 'go far, any direction'],
  ['HEAD_HEIGHT', 'hold the head up'],
  ['FOLLOW_PATH', 'follow a path I draw'],
];

// `known`: ListSpecies' species, in the server's order.
function createForm(known) {
  const species = h('select', {name: 'species'}, known.map(s =>
      h('option', {value: s.name, title: s.description}, `${s.name} (${s.dims}D, ${s.geneCount} genes)`)));
  const size = h('input', {name: 'size', type: 'number', min: 2, max: 100000, value: 60});
  const seed = h('input', {name: 'seed', type: 'number', min: 0, value: Math.floor(Math.random() * 1e6)});
  const display = h('input', {name: 'display', type: 'text', maxlength: 200, value: 'walkers'});
  const visibility = h('select', {name: 'visibility'},
      ['PRIVATE', 'PUBLIC'].map(v => h('option', {value: v}, v.toLowerCase())));
  const fitness =
      h('select', {name: 'fitness'},
        FITNESS.map(([value, label]) => h('option', {value}, label)));
  // The drawing pad, for FOLLOW_PATH, in the chosen species' dimensions.
  const padBox = h('div', {class: 'path-field', hidden: true});
  let pad = null;
  const dimsOf = () =>
      (known.find(s => s.name === species.value) || {dims: 2}).dims;
  const showPad = () => {
    const wanted = fitness.value === 'FOLLOW_PATH';
    padBox.hidden = !wanted;
    if (!wanted) return;
    if (!pad || pad.dims !== dimsOf()) {
      pad = new PathPad(dimsOf());
      padBox.replaceChildren(
          h('p', {class: 'muted'},
            dimsOf() === 3 ?
                'Draw where the head should go on the ground, then set its height.' :
                'Draw where the head should go, from the start on the left.'),
          pad.element);
    }
  };
  // The plain genetic algorithm, or a map of gaits (MAP-Elites) on the
  // server's default grid: displacement by head height, 10 x 10.
  const breeding = h('select', {name: 'breeding'},
      h('option', {value: 'ga'}, 'genetic algorithm: one best'),
      h('option', {value: 'map'}, 'map of gaits (MAP-Elites): many kinds'));
  fitness.addEventListener('change', showPad);
  species.addEventListener('change', showPad);
  const submit = h('button', {type: 'submit'}, 'Create population');
  const form =
      h('form', {class: 'card form', 'aria-labelledby': 'create-title'},
        h('h2', {id: 'create-title'}, 'New population'),
        field('Species', species), field('Size', size), field('Seed', seed),
        field('Name', display), field('Fitness', fitness),
        field('Breeding', breeding), padBox,
        field('Visibility', visibility), submit);
  form.addEventListener('submit', event => {
    event.preventDefault();
    act(submit, async () => {
      const request = {
        species: species.value,
        size: Number(size.value),
        seed: seed.value,
        displayName: display.value,
        visibility: visibility.value,
        fitness: fitness.value,
      };
      if (breeding.value === 'map') request.mapElites = {};
      if (fitness.value === 'FOLLOW_PATH') {
        const path = pad && pad.path();
        if (!path)
          throw new Error(
              'draw the path to follow first (a stroke of two points or more)');
        request.fitnessPath = path;
      }
      const population = await call('CreatePopulation', request);
      location.hash = hrefOf(population.name);
    });
  });
  return form;
}

function joinForm() {
  const code = h('input', {name: 'code', type: 'text', autocomplete: 'off', required: true});
  const submit = h('button', {type: 'submit'}, 'Join session');
  const form = h('form', {class: 'card form', 'aria-labelledby': 'join-title'},
      h('h2', {id: 'join-title'}, 'Join a breeding session'),
      field('Join code', code), submit);
  form.addEventListener('submit', event => {
    event.preventDefault();
    act(submit, async () => {
      const session = await call('JoinSession', {joinCode: code.value.trim()});
      notice(`joined ${session.name}`);
      location.hash = hrefOf(session.name);
    });
  });
  return form;
}

export async function renderHome(root, _params, signal) {
  const [populations, sessions, gallery, species] = await Promise.all([
    call('ListPopulations', {pageSize: 50}, {signal}),
    call('ListSessions', {pageSize: 50}, {signal}),
    call('ListGallery', {pageSize: 24}, {signal}),
    call('ListSpecies', {}, {signal}),
  ]);
  const pops = populations.populations || [];
  const entries = gallery.entries || [];
  const mine = sessions.sessions || [];
  root.append(
      h('h1', {}, 'Populations'),
      pops.length ? h('ul', {class: 'cards', id: 'populations'}, pops.map(p => populationCard(p, signal))) :
          h('p', {class: 'muted'}, 'No populations yet: create one below.'),
      h('h2', {}, 'Breeding sessions'),
      mine.length ?
          h('ul', {class: 'plain', id: 'sessions'}, mine.map(s => h('li', {},
              h('a', {href: hrefOf(s.name)}, s.name), ` on ${s.population}, generation ${num(s.generation)}, `,
              `${(s.members || []).length} members, owner ${s.owner || 'anonymous'}`))) :
          h('p', {class: 'muted'}, 'You are in no session.'),
      h('h2', {}, 'Gallery'),
      entries.length ? h('ul', {class: 'cards', id: 'gallery'}, entries.map(galleryCard)) :
          h('p', {class: 'muted'}, 'Nothing published yet.'),
      h('div', {class: 'forms'}, createForm(species.species || []), joinForm()));
}
