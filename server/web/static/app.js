// The evo studio: a single page over the evo.v1 API. Routes live in the URL's
// fragment (#/populations/3), so evod serves one page and the token never
// appears in a URL.
import {call, setToken, token} from './api.js';
import {h, clearError, showError} from './ui.js';
import {clearTraces} from './trace.js';
import {renderHome} from './page_home.js';
import {renderPopulation} from './page_population.js';
import {renderSession} from './page_session.js';
import {renderGenome} from './page_genome.js';

const routes = [
  [/^#\/?$/, renderHome],
  [/^#\/populations\/(\d+)$/, renderPopulation],
  [/^#\/sessions\/(\d+)$/, renderSession],
  [/^#\/genomes\/(\d+)$/, renderGenome],
];

let current = null;  // {controller}: the shown page's streams stop on abort
let signedIn = false;

function main() {
  return document.getElementById('main');
}

function renderAccount(mode) {
  const account = document.getElementById('account');
  if (mode === 'open') {
    account.replaceChildren(h('span', {class: 'muted'}, 'single-user mode (no sign-in)'));
  } else if (mode === 'token') {
    account.replaceChildren(
        h('span', {class: 'muted'}, 'signed in with a token'),
        h('button', {type: 'button', class: 'link', onclick: signOut}, 'Sign out'));
  } else {
    account.replaceChildren();
  }
}

function signOut() {
  setToken('');
  clearTraces();
  signedIn = false;
  renderAccount('none');
  route();
}

// The sign-in form: an API token from `evod user add NAME`.
function renderLogin(message) {
  renderAccount('none');
  const input = h('input', {id: 'token', type: 'password', autocomplete: 'off',
                            spellcheck: 'false', placeholder: 'evo_…', required: true});
  const error = h('p', {class: 'error', id: 'login-error', role: 'alert'}, message || '');
  const form = h('form', {class: 'card login', 'aria-labelledby': 'login-title'},
      h('h1', {id: 'login-title'}, 'Sign in to evo'),
      h('p', {}, 'Paste the API token that ', h('code', {}, 'evod user add NAME'),
        ' printed. It stays in this tab only.'),
      h('label', {for: 'token'}, 'API token'), input,
      h('button', {type: 'submit'}, 'Sign in'), error);
  form.addEventListener('submit', async event => {
    event.preventDefault();
    setToken(input.value.trim());
    try {
      await call('GetServerStatus', {});
      signedIn = true;
      clearTraces();
      renderAccount('token');
      route();
    } catch (e) {
      setToken('');
      error.textContent = String(e);
    }
  });
  main().replaceChildren(form);
  input.focus();
}

// Whether this evod needs a token (GET /api/config), and if so whether the
// tab holds one the server accepts. Without a token the sign-in form shows
// and nothing is called, so no call is refused for want of one.
async function checkAccess() {
  const response = await fetch('/api/config', {credentials: 'omit', cache: 'no-store'});
  const config = await response.json();
  if (!config.authRequired) {
    signedIn = true;
    renderAccount('open');
    return true;
  }
  if (!token()) {
    renderLogin('');
    return false;
  }
  try {
    await call('GetServerStatus', {});
    signedIn = true;
    renderAccount('token');
    return true;
  } catch (e) {
    if (e.status === 'UNAUTHENTICATED') {
      setToken('');
      renderLogin(String(e));
      return false;
    }
    throw e;
  }
}

export async function route() {
  if (current) current.controller.abort();
  const controller = new AbortController();
  current = {controller};
  clearError();
  if (!signedIn && !(await checkAccess())) return;
  const hash = location.hash || '#/';
  const root = h('div', {class: 'page'});
  main().replaceChildren(root);
  for (const [pattern, render] of routes) {
    const match = hash.match(pattern);
    if (!match) continue;
    try {
      await render(root, match.slice(1), controller.signal);
    } catch (e) {
      if (e.name === 'AbortError') return;
      if (e.status === 'UNAUTHENTICATED') {
        signedIn = false;
        renderLogin(String(e));
        return;
      }
      showError(e);
    }
    return;
  }
  root.append(h('h1', {}, 'Not found'), h('p', {}, `Nothing at ${hash}. `,
      h('a', {href: '#/'}, 'Home')));
}

window.addEventListener('hashchange', route);
window.addEventListener('DOMContentLoaded', () => {
  route().catch(showError);
});
