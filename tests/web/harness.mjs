// Shared by the studio's browser test and benchmark: a real evod (temporary
// database, loopback ports picked by the kernel), its users, the HTTP API from
// Node, and Debian's chromium driven by playwright-core. Nothing here leaves
// the machine: every address is 127.0.0.1.
import {spawn, execFileSync} from 'node:child_process';
import {mkdtempSync} from 'node:fs';
import {tmpdir} from 'node:os';
import {join} from 'node:path';
import {chromium} from 'playwright-core';

export const CHROMIUM = process.env.EVO_CHROMIUM || '/usr/bin/chromium';

// --evod PATH --evo PATH from argv (CMake passes them).
export function args() {
  const out = {};
  const argv = process.argv.slice(2);
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i].startsWith('--')) out[argv[i].slice(2)] = argv[i + 1], ++i;
  }
  if (!out.evod) throw new Error('usage: --evod PATH [--evo PATH] [--screenshots DIR]');
  return out;
}

// A real evod. start() waits for both of its ready lines.
export class Evod {
  constructor(evodPath, {auth = true, workers = 2, extra = []} = {}) {
    this.path = evodPath;
    this.dir = mkdtempSync(join(tmpdir(), 'evo-studio-'));
    this.db = join(this.dir, 'evo.db');
    this.auth = auth;
    this.workers = workers;
    this.extra = extra;
  }

  addUser(name) {
    // --create: the users are made before evod first opens the database.
    return execFileSync(this.path, ['user', 'add', name, '--db', this.db, '--create'],
                        {encoding: 'utf8'}).trim();
  }

  start() {
    const flags = ['--db', this.db, '--listen', '127.0.0.1:0', '--http', '127.0.0.1:0',
                   '--workers', String(this.workers), ...this.extra];
    if (!this.auth) flags.push('--insecure-no-auth');
    this.process = spawn(this.path, flags, {stdio: ['ignore', 'pipe', 'pipe']});
    this.stderr = '';
    this.process.stderr.on('data', d => { this.stderr += d; });
    return new Promise((resolve, reject) => {
      let out = '';
      const timer = setTimeout(() => reject(new Error(`evod did not start: ${this.stderr}`)), 20000);
      this.process.on('exit', code => reject(new Error(`evod exited ${code}: ${this.stderr}`)));
      this.process.stdout.on('data', d => {
        out += d;
        const web = out.match(/evod web on (http:\/\/[^\s]+)/);
        const grpc = out.match(/evod listening on ([^\s]+)/);
        if (web && grpc) {
          clearTimeout(timer);
          this.url = web[1];
          this.grpc = grpc[1];
          resolve(this);
        }
      });
    });
  }

  stop() {
    if (!this.process || this.process.exitCode !== null) return Promise.resolve();
    return new Promise(resolve => {
      this.process.on('exit', resolve);
      this.process.kill('SIGTERM');
    });
  }

  // One evo.v1 call over HTTP as `token` ('' for none).
  async call(method, request, token = '') {
    const headers = {'Content-Type': 'application/json'};
    if (token) headers.Authorization = `Bearer ${token}`;
    const response = await fetch(`${this.url}api/evo.v1.Evo/${method}`, {
      method: 'POST', headers, body: JSON.stringify(request || {}),
    });
    const body = await response.json();
    if (!response.ok) {
      const e = new Error(`${method}: ${body.status}: ${body.message}`);
      e.body = body;
      e.httpStatus = response.status;
      throw e;
    }
    return body;
  }

  // Polls until the population is idle (bounded: `seconds`).
  async waitIdle(population, token, seconds = 120) {
    const deadline = Date.now() + seconds * 1000;
    while (Date.now() < deadline) {
      const p = await this.call('GetPopulation', {name: population}, token);
      if (p.state === 'IDLE' && Number(p.latest.evaluated) === Number(p.latest.members)) return p;
      await new Promise(resolve => setTimeout(resolve, 100));
    }
    throw new Error(`${population} still evolving after ${seconds} s`);
  }
}

// Debian's chromium, headless, with nothing that reaches out of the machine.
export function launchBrowser() {
  return chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync',
           '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
}

// Records every console error, page error, failed request and HTTP error
// response of a page. `expect(pattern)` allows the next matching one (an
// error a test provokes on purpose); problems() lists the rest.
export function watchPage(page, label) {
  const seen = [];
  const allowed = [];
  const record = text => {
    const i = allowed.findIndex(p => p.test(text));
    if (i >= 0) allowed.splice(i, 1);
    else seen.push(`${label}: ${text}`);
  };
  page.on('console', m => { if (m.type() === 'error') record(`console: ${m.text()}`); });
  page.on('pageerror', e => record(`page error: ${e.message}`));
  page.on('requestfailed', r => {
    // A call the page cancels itself when it navigates away (its pages abort
    // their calls and streams) is not a failure: ERR_ABORTED comes only from
    // the browser's side; a server that fails gives another error.
    const text = r.failure()?.errorText || '';
    if (text === 'net::ERR_ABORTED' && r.url().includes('/api/evo.v1.Evo/')) return;
    record(`request failed: ${r.url()} ${text}`);
  });
  page.on('response', r => { if (r.status() >= 400) record(`HTTP ${r.status()}: ${r.url()}`); });
  return {
    expect(pattern) { allowed.push(pattern); },
    problems() { return seen.slice(); },
  };
}

// Signs in on the studio's form.
export async function signIn(page, url, token) {
  await page.goto(url);
  await page.fill('#token', token);
  await page.click('form.login button[type=submit]');
  await page.waitForSelector('#account button');
}
