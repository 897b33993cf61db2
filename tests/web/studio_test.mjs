// The studio in a real browser (Debian's chromium, headless, through
// playwright-core) against a real evod with authentication: two users breed
// one population together in two browser contexts, figures animate, the chart
// grows, the 3D view renders, errors are the server's own, and no page logs a
// console error or a failed request it did not provoke on purpose.
//
//   node --test-reporter=spec tests/web/studio_test.mjs --evod build/server/evod \
//        --evo build/client/evo [--screenshots DIR]
import {test, before, after} from 'node:test';
import assert from 'node:assert/strict';
import {execFileSync} from 'node:child_process';
import {mkdirSync} from 'node:fs';
import {join} from 'node:path';
import {args, Evod, launchBrowser, watchPage, signIn} from './harness.mjs';

const opts = args();
const evod = new Evod(opts.evod);
let browser, alice, bob, carol;
let walkers, morphs, session, joinCode;
const watchers = [];
const SECOND = 1000;
// How long a change made in one page (or the CLI) may take to show in another.
const LIVE = 10 * SECOND;

async function contextFor(label) {
  const context = await browser.newContext({viewport: {width: 1280, height: 900}});
  const page = await context.newPage();
  const watcher = watchPage(page, label);
  watchers.push(watcher);
  return {context, page, watcher};
}

async function screenshot(page, name) {
  if (!opts.screenshots) return;
  mkdirSync(opts.screenshots, {recursive: true});
  await page.screenshot({path: join(opts.screenshots, name)});
}

// The canvas's pixels as a data URL, to compare frames.
function canvasPixels(page, selector) {
  return page.$eval(selector, c => c.toDataURL());
}

// Counts pixels that differ from the background: a blank tile has none.
function inkedPixels(page, selector) {
  return page.$eval(selector, c => {
    const data = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let inked = 0;
    for (let i = 0; i < data.length; i += 4) {
      if (data[i] < 120 && data[i + 1] < 120 && data[i + 2] < 120) ++inked;
    }
    return inked;
  });
}

before(async () => {
  const tokens = {alice: evod.addUser('alice'), bob: evod.addUser('bob'), carol: evod.addUser('carol')};
  await evod.start();
  evod.tokens = tokens;
  walkers = await evod.call('CreatePopulation', {species: 'walker2d', size: 24, seed: 7,
                                                 displayName: 'walkers'}, tokens.alice);
  await evod.call('Evolve', {population: walkers.name, generations: 3, detach: true}, tokens.alice);
  morphs = await evod.call('CreatePopulation', {species: 'morph3d', size: 6, seed: 3,
                                                displayName: 'morphs'}, tokens.alice);
  await evod.waitIdle(walkers.name, tokens.alice);
  await evod.waitIdle(morphs.name, tokens.alice);
  session = await evod.call('CreateSession', {population: walkers.name}, tokens.alice);
  joinCode = session.joinCode;
  browser = await launchBrowser();
  alice = await contextFor('alice');
  bob = await contextFor('bob');
  carol = await contextFor('carol');
});

after(async () => {
  if (browser) await browser.close();
  await evod.stop();
});

test('a wrong token shows the server\'s error', async () => {
  const {page, watcher} = carol;
  watcher.expect(/HTTP 401: .*GetServerStatus/);  // the wrong token, on purpose
  watcher.expect(/console: Failed to load resource.*401/);
  await page.goto(evod.url);
  await page.fill('#token', 'evo_this-is-not-a-token');
  await page.click('form.login button[type=submit]');
  await page.waitForFunction(() => document.querySelector('#login-error').textContent.length > 0);
  const text = await page.textContent('#login-error');
  assert.match(text, /^UNAUTHENTICATED: /);
  // Word for word what gRPC clients get.
  const grpc = await evod.call('GetServerStatus', {}, 'evo_this-is-not-a-token').catch(e => e.body);
  assert.equal(text, `UNAUTHENTICATED: ${grpc.message}`);
});

test('home lists the population with an animated thumbnail', async () => {
  const {page} = alice;
  await signIn(page, evod.url, evod.tokens.alice);
  await page.waitForSelector('#populations .tile canvas[data-ready=true]');
  const titles = await page.$$eval('#populations h3', hs => hs.map(x => x.textContent));
  assert.deepEqual(titles.sort(), ['morphs', 'walkers']);
  await screenshot(page, 'studio-home.png');
});

test('a population: 12 animated tiles, one chart point per generation', async () => {
  const {page} = alice;
  await page.goto(`${evod.url}#/${walkers.name}`);
  await page.waitForFunction(() => document.querySelectorAll('#grid .tile canvas[data-ready=true]').length === 12,
                             null, {timeout: 20 * SECOND});
  const labels = await page.$$eval('#grid .tile', ts => ts.map(t => t.getAttribute('aria-label')));
  assert.equal(labels.length, 12);
  for (const label of labels) assert.match(label, /^genomes\/\d+, fitness -?\d+\.\d\d m/);
  // Best first.
  const fitness = labels.map(l => Number(l.match(/fitness (-?[\d.]+) m/)[1]));
  assert.deepEqual(fitness, [...fitness].sort((a, b) => b - a));
  const first = '#grid .tile:first-child canvas';
  const a = await canvasPixels(page, first);
  await page.waitForTimeout(200);
  const b = await canvasPixels(page, first);
  assert.notEqual(a, b, 'the tile did not move in 200 ms');
  assert.ok(await inkedPixels(page, first) > 50, 'the tile is blank');
  await page.waitForFunction(() => document.querySelector('#chart').dataset.points === '4');
  await screenshot(page, 'studio-population.png');
});

test('the map of gaits is a heat map whose cells open their best genome', async () => {
  const {page} = alice;
  await page.goto(`${evod.url}#/${walkers.name}`);
  await page.waitForFunction(() => Number(document.querySelector('#gait-map')?.dataset.cells) > 0,
                             null, {timeout: 20 * SECOND});
  const map = await evod.call('GetGaitMap', {population: walkers.name,
                                            x: {bins: 10}, y: {bins: 10}}, evod.tokens.alice);
  assert.equal(map.x.measure, 'MEASURE_DISPLACEMENT');
  assert.equal(map.y.measure, 'MEASURE_HEAD_HEIGHT');
  const shown = Number(await page.$eval('#gait-map', c => c.dataset.cells));
  assert.equal(shown, map.cells.length);
  assert.ok(map.cells.length >= 3, `${map.cells.length} cells: the walkers all move alike?`);
  // The best cell, clicked where the page draws it (64 px of labels on the
  // left, 34 px cells, 8 px above, y rising up the page).
  const best = map.cells.reduce((a, c) => (Number(c.bestFitness) > Number(a.bestFitness) ? c : a));
  await page.$eval('#gait-map', c => c.scrollIntoView());
  await screenshot(page, 'studio-gait-map.png');
  const box = await (await page.$('#gait-map')).boundingBox();
  const scale = box.width / await page.$eval('#gait-map', c => c.width);
  const x = box.x + (64 + (Number(best.x || 0) + 0.5) * 34) * scale;
  const y = box.y + (8 + (9 - Number(best.y || 0) + 0.5) * 34) * scale;
  await page.mouse.click(x, y);
  await page.waitForFunction(name => location.hash === `#/${name}`, best.bestGenome, {timeout: 5 * SECOND});
  // Choosing another measure redraws the map from the server.
  await page.goto(`${evod.url}#/${walkers.name}`);
  await page.waitForFunction(() => Number(document.querySelector('#gait-map')?.dataset.cells) > 0);
  await page.selectOption('#map-y', 'MEASURE_MOTOR_CLOCK');
  await page.waitForFunction(() => /by y motor clock: \d+ of 100 cells/.test(
      document.querySelector('#gait-map-caption').textContent));
});

test('the chart grows live while the population evolves', async () => {
  const {page} = alice;
  await page.fill('#evolve-count', '2');
  await page.click('#evolve');
  await page.waitForFunction(() => document.querySelector('#chart').dataset.points === '6',
                             null, {timeout: 60 * SECOND});
  await page.waitForFunction(() => document.querySelector('#progress-text').textContent.includes('idle'),
                             null, {timeout: 30 * SECOND});
  const stats = await evod.call('ListGenerationStats', {population: walkers.name}, evod.tokens.alice);
  assert.equal(stats.generations.length, 6);
  await page.waitForFunction(() => document.querySelector('#grid').dataset.generation === '5',
                             null, {timeout: 20 * SECOND});
});

test('two users breed one session: votes, CLI votes and Advance reach both pages', async () => {
  const a = alice.page, b = bob.page;
  await signIn(b, evod.url, evod.tokens.bob);
  await b.fill('#join-title ~ label input, form[aria-labelledby=join-title] input', joinCode);
  await b.click('form[aria-labelledby=join-title] button');
  await b.waitForURL(/#\/sessions\/\d+$/);
  await a.goto(`${evod.url}#/${session.name}`);
  for (const page of [a, b]) {
    await page.waitForFunction(() => document.querySelectorAll('#brood .tile canvas[data-ready=true]').length === 12,
                               null, {timeout: 20 * SECOND});
  }
  assert.equal(await a.textContent('#join-code'), joinCode, 'the owner sees the join code');
  assert.equal(await b.$('#join-code'), null, 'a member does not');
  // The owner's "New code": the page shows the new code, the old one admits
  // nobody, and the new one does.
  await a.click('#rotate-code');
  await a.waitForFunction(old => document.querySelector('#join-code').textContent !== old, joinCode);
  const rotated = await a.textContent('#join-code');
  assert.match(rotated, /^[0-9a-f]{32}$/);
  await assert.rejects(evod.call('JoinSession', {joinCode}, evod.tokens.carol),
                       e => e.httpStatus === 404);
  const joined = await evod.call('JoinSession', {joinCode: rotated}, evod.tokens.carol);
  assert.equal(joined.name, session.name);
  await a.waitForFunction(() => document.querySelector('#members').textContent.includes('bob'));

  const genome = await a.$eval('#brood .tile', t => t.dataset.genome);
  const tile = `#brood .tile[data-genome="${genome}"]`;
  // Alice votes in her page; Bob's page shows it, within a second on an idle
  // machine (printed below). The bound here (LIVE) only catches a change that
  // never arrives: a timing target belongs in a benchmark, not in a test that
  // a loaded CI machine would fail by chance.
  const clicked = Date.now();
  await a.click(`button[aria-label="vote up ${genome}"]`);
  await b.waitForFunction(sel => document.querySelector(sel).dataset.points === '1', tile, {timeout: LIVE});
  const seen = Date.now() - clicked;
  // Bob votes from the keyboard.
  await b.focus(`button[aria-label="vote up ${genome}"]`);
  await b.keyboard.press('Enter');
  await a.waitForFunction(sel => document.querySelector(sel).dataset.points === '2', tile, {timeout: LIVE});
  // A vote made with the CLI (Bob withdraws) shows in both pages.
  execFileSync(opts.evo, ['--server', evod.grpc, '--token', evod.tokens.bob,
                          'session', 'vote', session.name, genome, '0']);
  for (const page of [a, b]) {
    await page.waitForFunction(sel => document.querySelector(sel).dataset.points === '1', tile, {timeout: LIVE});
  }
  await b.click(`button[aria-label="pick ${genome}"]`);
  await a.waitForFunction(sel => document.querySelector(sel).textContent.includes('1 pick'), tile, {timeout: LIVE});
  await screenshot(a, 'studio-session.png');
  // Advance in Bob's page moves both to the next generation.
  const before = Number(await a.$eval('#brood', g => g.dataset.generation));
  await b.click('#advance');
  for (const page of [a, b]) {
    await page.waitForFunction(g => Number(document.querySelector('#brood').dataset.generation) === g + 1,
                               before, {timeout: 5 * SECOND});
  }
  console.log(`# vote seen in the other browser after ${seen} ms`);
});

test('a stranger cannot open a private population: the same NOT_FOUND as gRPC', async () => {
  const {page, watcher} = carol;
  watcher.expect(/HTTP 404: .*GetPopulation/);
  watcher.expect(/console: Failed to load resource.*404/);
  await signIn(page, evod.url, evod.tokens.carol);
  await page.goto(`${evod.url}#/${morphs.name}`);
  await page.waitForSelector('#alert:not([hidden])');
  const shown = await page.textContent('#alert .alert-text');
  const id = morphs.name.split('/')[1];
  assert.equal(shown, `NOT_FOUND: population ${id} does not exist`);
  const missing = await evod.call('GetPopulation', {name: 'populations/99999'}, evod.tokens.carol)
      .catch(e => e.body);
  assert.equal(missing.message, 'population 99999 does not exist');
});

test('a genome page plays, scrubs and shows its family tree', async () => {
  const {page} = alice;
  const best = (await evod.call('ListGenomes', {population: walkers.name, order: 'BY_FITNESS', pageSize: 1},
                                evod.tokens.alice)).genomes[0];
  await page.goto(`${evod.url}#/${best.name}`);
  await page.waitForSelector('#large-figure');
  await page.waitForSelector('#lineage .tile');
  const t0 = await page.textContent('#time');
  await page.waitForTimeout(300);
  assert.notEqual(await page.textContent('#time'), t0, 'the time readout did not advance');
  await page.click('#play');  // pause
  await page.$eval('#scrub', s => { s.value = '5'; s.dispatchEvent(new Event('input')); });
  assert.match(await page.textContent('#time'), /^t = 5\.00 s \/ 10\.00 s$/);
  const genes = await page.$$eval('#genes li', items => items.length);
  assert.equal(genes, 17);
  await screenshot(page, 'studio-genome.png');
  // Publish it, then branch a population of one's own from it.
  await page.fill('#publish-title', 'the hopper');
  await page.click('#publish');
  await page.waitForFunction(() => /published as gallery\/\d+/.test(document.querySelector('#notice').textContent));
  await page.click('#branch');
  await page.waitForURL(/#\/populations\/\d+$/);
  await page.waitForFunction(name => document.querySelector('h1')?.textContent === `branch of ${name}`, best.name);
  await page.goto(`${evod.url}#/`);
  await page.waitForSelector('#gallery .tile canvas[data-ready=true]');
  assert.deepEqual(await page.$$eval('#gallery h3', hs => hs.map(x => x.textContent)), ['the hopper']);
});

test('morph3d renders in 3D and orbits by dragging', async () => {
  const {page} = alice;
  const genome = (await evod.call('ListGenomes', {population: morphs.name, order: 'BY_FITNESS', pageSize: 1},
                                  evod.tokens.alice)).genomes[0];
  await page.goto(`${evod.url}#/${genome.name}`);
  const canvas = await page.waitForSelector('#view3d');
  await page.click('#play');  // pause, so only the orbit moves the picture
  const still = await canvas.screenshot();
  const box = await canvas.boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 120, box.y + box.height / 2 + 30, {steps: 5});
  await page.mouse.up();
  await page.waitForTimeout(100);
  const orbited = await canvas.screenshot();
  assert.ok(!still.equals(orbited), 'dragging did not orbit the camera');
  // Not blank: the screenshot is far larger than a flat colour compresses to.
  assert.ok(still.length > 20000, `3D view looks blank (${still.length} bytes)`);
  await screenshot(page, 'studio-3d.png');
});

test('the home form offers every species and starts a vertebrate3d population', async () => {
  const {page} = alice;
  await page.goto(`${evod.url}#/`);
  await page.waitForSelector('form select[name=species]');
  const offered = await page.$$eval('form select[name=species] option', os => os.map(o => o.value));
  assert.deepEqual(offered, ['walker2d', 'morph2d', 'morph3d', 'vertebrate2d', 'vertebrate3d']);
  await page.selectOption('form select[name=species]', 'vertebrate3d');
  await page.$eval('form input[name=size]', input => { input.value = '8'; });
  await page.$eval('form input[name=display]', input => { input.value = 'spines'; });
  await page.click('form button[type=submit]');
  await page.waitForFunction(() => /^#\/populations\/\d+$/.test(location.hash), null, {timeout: 10 * SECOND});
  await page.waitForFunction(() => document.querySelectorAll('#grid .tile canvas[data-ready=true]').length === 8,
                             null, {timeout: 30 * SECOND});
  const first = '#grid .tile:first-child canvas';
  assert.ok(await inkedPixels(page, first) > 50, 'the vertebrate tile is blank');
  const name = await page.evaluate(() => location.hash.slice(2));
  const population = await evod.call('GetPopulation', {name}, evod.tokens.alice);
  assert.equal(population.species, 'vertebrate3d');
  assert.equal(population.displayName, 'spines');
  await screenshot(page, 'studio-vertebrates.png');
});

test('a path drawn with the mouse becomes a FOLLOW_PATH population', async () => {
  const {page} = alice;
  await page.goto(`${evod.url}#/`);
  await page.waitForSelector('form select[name=fitness]');
  await page.selectOption('form select[name=species]', 'walker2d');
  await page.selectOption('form select[name=fitness]', 'FOLLOW_PATH');
  const pad = await page.waitForSelector('form canvas.path-pad');
  // Without a stroke the form refuses, in the page, before asking the server.
  await page.click('form button[type=submit]');
  await page.waitForFunction(() => /draw the path/.test(document.getElementById('alert').textContent));
  // A hop: from the start up over a hump and down, drawn in steps.
  const box = await pad.boundingBox();
  const at = (x, y) => [box.x + box.width * x, box.y + box.height * y];
  await page.mouse.move(...at(0.07, 0.7));
  await page.mouse.down();
  for (let i = 1; i <= 30; ++i) {
    const u = i / 30;
    await page.mouse.move(...at(0.07 + 0.6 * u, 0.7 - 0.35 * Math.sin(Math.PI * u)));
  }
  await page.mouse.up();
  const count = await page.$eval('.path-count', e => e.textContent);
  assert.match(count, /^\d+ points$/);
  await screenshot(page, 'studio-path-pad.png');
  await page.$eval('form input[name=size]', input => { input.value = '6'; });
  await page.$eval('form input[name=display]', input => { input.value = 'hoppers'; });
  await page.click('form button[type=submit]');
  await page.waitForFunction(() => /^#\/populations\/\d+$/.test(location.hash), null, {timeout: 10 * SECOND});
  const name = await page.evaluate(() => location.hash.slice(2));
  const population = await evod.call('GetPopulation', {name}, evod.tokens.alice);
  assert.equal(population.fitness, 'FOLLOW_PATH');
  const points = population.fitnessPath.points.map(Number);
  const times = (population.fitnessPath.times || []).map(Number);
  assert.ok(points.length >= 20 && points.length % 2 === 0, `${points.length} coordinates`);
  assert.equal(times.length, points.length / 2, 'the drawing\'s timing is kept');
  // Drawn left to right, rising and falling: x grows, and the middle is higher
  // than both ends (y up, in standing heights above the ground).
  const xs = points.filter((_, i) => i % 2 === 0), ys = points.filter((_, i) => i % 2 === 1);
  assert.ok(xs[xs.length - 1] > xs[0] + 3, `x from ${xs[0]} to ${xs[xs.length - 1]}`);
  const middle = ys[Math.floor(ys.length / 2)];
  assert.ok(middle > ys[0] + 0.5 && middle > ys[ys.length - 1] + 0.5, `heights ${ys[0]}, ${middle}, ${ys[ys.length - 1]}`);
  // The population page shows the path, and its figures once evaluated, each
  // labelled with its path error.
  await page.waitForSelector('#fitness-path canvas');
  await page.waitForFunction(() => document.querySelectorAll('#grid .tile canvas[data-ready=true]').length === 6,
                             null, {timeout: 30 * SECOND});
  const label = await page.$eval('#grid .tile .tile-fitness', e => e.textContent);
  assert.match(label, /^path error \d+\.\d{3} standing heights$/);
  await screenshot(page, 'studio-path-population.png');
});

test('the home form starts a MAP-Elites population, whose map is its own grid', async () => {
  const {page} = alice;
  await page.goto(`${evod.url}#/`);
  await page.waitForSelector('form select[name=breeding]');
  await page.selectOption('form select[name=species]', 'walker2d');
  await page.selectOption('form select[name=fitness]', 'UPRIGHT_DISPLACEMENT');
  await page.selectOption('form select[name=breeding]', 'map');
  await page.$eval('form input[name=size]', input => { input.value = '20'; });
  await page.$eval('form input[name=display]', input => { input.value = 'many gaits'; });
  await page.click('form button[type=submit]');
  await page.waitForFunction(() => /^#\/populations\/\d+$/.test(location.hash), null, {timeout: 10 * SECOND});
  const name = await page.evaluate(() => location.hash.slice(2));
  const population = await evod.call('GetPopulation', {name}, evod.tokens.alice);
  assert.equal(population.mapElites.x.measure, 'MEASURE_DISPLACEMENT');
  assert.equal(population.mapElites.y.measure, 'MEASURE_HEAD_HEIGHT');
  assert.equal(population.mapElites.x.bins, 10);
  // Four generations from the page's Evolve button.
  await page.waitForSelector('#evolve-count');
  await page.$eval('#evolve-count', input => { input.value = '4'; });
  await page.click('#evolve');
  for (let i = 0; i < 600; ++i) {  // at most 60 s
    const p = await evod.call('GetPopulation', {name}, evod.tokens.alice);
    if (p.state === 'IDLE' && Number(p.generation) === 4) break;
    await page.waitForTimeout(100);
  }
  await page.goto(`${evod.url}#/`);
  await page.goto(`${evod.url}#/${name}`);
  await page.waitForFunction(() => Number(document.querySelector('#gait-map')?.dataset.cells) > 1,
                             null, {timeout: 20 * SECOND});
  const caption = await page.$eval('#gait-map-caption', e => e.textContent);
  assert.match(caption, /^x displacement \(m\) by y head height \(m\): \d+ of 100 cells/);
  assert.match(await page.$eval('.map-section', e => e.textContent), /breeds as a map of gaits/);
  // A generation holds the elites as well as the 20 children.
  const members = Number((await page.$eval('.pager', e => e.textContent)).match(/(\d+) in this generation/)[1]);
  assert.ok(members > 20, `${members} members`);
  await page.$eval('#gait-map', c => c.scrollIntoView());
  await screenshot(page, 'studio-map-elites.png');
});

test('a genome page transplants another genome\'s motor program onto its body', async () => {
  const {page} = alice;
  const [walker] = (await evod.call('ListGenomes', {population: walkers.name, order: 'BY_FITNESS',
                                                    pageSize: 1}, evod.tokens.alice)).genomes;
  const [morph] = (await evod.call('ListGenomes', {population: morphs.name, pageSize: 1},
                                   evod.tokens.alice)).genomes;
  await page.goto(`${evod.url}#/${morph.name}`);
  await page.waitForSelector('#transplant-motor');
  await page.fill('#transplant-motor', walker.name.split('/')[1]);  // a bare id will do
  await page.click('#transplant');
  await page.waitForFunction(name => location.hash !== `#/${name}` && /^#\/genomes\/\d+$/.test(location.hash),
                             morph.name, {timeout: 10 * SECOND});
  const child = await evod.call('GetGenome', {name: await page.evaluate(() => location.hash.slice(2))},
                                evod.tokens.alice);
  assert.equal(child.origin, 'TRANSPLANT');
  assert.deepEqual(child.parents, [morph.name, walker.name]);
  assert.equal(child.population, morphs.name);
  assert.equal(child.species, morph.species);
  // The child's page shows both parents in its family tree.
  await page.waitForSelector(`#lineage [data-genome="${walker.name}"]`, {timeout: 10 * SECOND});
  await page.waitForSelector(`#lineage [data-genome="${morph.name}"]`);
});

test('no page logged a console error or a failed request', () => {
  const problems = watchers.flatMap(w => w.problems());
  assert.deepEqual(problems, []);
});
