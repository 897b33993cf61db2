// The studio's benchmark, in headless chromium against a real evod:
//   - time from navigation to a fully drawn 12-tile brood (every tile's trace
//     fetched and drawn), median of `--runs` cold page loads;
//   - display trace bytes per tile, as sent (gzip) and as decoded JSON;
//   - frames per second with 12 animated tiles, over 5 s.
// For walker2d and for morph3d broods (the 3D tiles are projected on a 2D
// canvas). Prints a table; exits non-zero only when something fails to load.
//
//   node tests/web/studio_bench.mjs --evod build/server/evod [--runs 5]
import {Evod, args, launchBrowser} from './harness.mjs';

const opts = args();
const RUNS = Number(opts.runs || 5);
const FPS_SECONDS = Number(opts['fps-seconds'] || 5);

function median(values) {
  const s = [...values].sort((a, b) => a - b);
  return s[Math.floor(s.length / 2)];
}

async function broodSession(evod, species, seed) {
  const p = await evod.call('CreatePopulation', {species, size: 24, seed, displayName: species});
  await evod.call('Evolve', {population: p.name, generations: 1, detach: true});
  await evod.waitIdle(p.name, '');
  return evod.call('CreateSession', {population: p.name, broodSize: 12});
}

async function measure(browser, evod, session) {
  const loads = [];
  let encoded = 0, decoded = 0, traces = 0;
  for (let run = 0; run < RUNS; ++run) {
    const context = await browser.newContext({viewport: {width: 1280, height: 900}});
    const page = await context.newPage();
    const start = Date.now();
    await page.goto(`${evod.url}#/${session.name}`);
    await page.waitForFunction(() => document.querySelectorAll('#brood .tile canvas[data-ready=true]').length === 12,
                               null, {timeout: 60000});
    // The next frame has drawn every tile.
    await page.evaluate(() => new Promise(resolve => requestAnimationFrame(() => requestAnimationFrame(resolve))));
    loads.push(Date.now() - start);
    await page.waitForTimeout(200);
    if (run === 0) {
      // Resource Timing: the body bytes as sent (gzip or not) and decoded.
      await page.waitForFunction(() => performance.getEntriesByType('resource')
          .filter(e => e.name.endsWith('/GetTrace')).length >= 12);
      const sizes = await page.evaluate(() => performance.getEntriesByType('resource')
          .filter(e => e.name.endsWith('/GetTrace')).map(e => [e.encodedBodySize, e.decodedBodySize]));
      for (const [e, d] of sizes) { encoded += e; decoded += d; ++traces; }
      const before = await page.evaluate(() => window.evoStudioStats.frames);
      await page.waitForTimeout(FPS_SECONDS * 1000);
      const frames = await page.evaluate(() => window.evoStudioStats.frames) - before;
      loads.fps = frames / FPS_SECONDS;
    }
    await context.close();
  }
  if (traces !== 12) throw new Error(`expected 12 trace responses, saw ${traces}`);
  return {load: median(loads), min: Math.min(...loads), fps: loads.fps,
          encoded: encoded / traces, decoded: decoded / traces};
}

const evod = new Evod(opts.evod, {auth: false});
await evod.start();
const browser = await launchBrowser();
try {
  const rows = [];
  for (const [species, seed] of [['walker2d', 11], ['morph3d', 12]]) {
    const session = await broodSession(evod, species, seed);
    rows.push([species, await measure(browser, evod, session)]);
  }
  console.log(`studio_bench: ${RUNS} cold loads each, headless chromium (software rendering), 2-core machine`);
  console.log('species   | 12-tile brood drawn (median, min) | trace bytes/tile sent (decoded) | fps, 12 tiles');
  for (const [species, r] of rows) {
    console.log(`${species.padEnd(9)} | ${String(r.load).padStart(6)} ms, ${String(r.min).padStart(6)} ms` +
        `             | ${Math.round(r.encoded).toString().padStart(7)} (${Math.round(r.decoded)})` +
        `              | ${r.fps.toFixed(1)}`);
  }
} finally {
  await browser.close();
  await evod.stop();
}
