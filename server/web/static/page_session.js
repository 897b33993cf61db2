// A breeding session: the brood as a grid of animated figures, each with
// vote up, vote down and pick and its tally; members, the join code (shown to
// the owner only: the server sends it to nobody else), Advance, and a live
// event log. WatchSession keeps it current: another member's vote, pick, join
// or new generation shows within a second.
import {call, stream, num, idOf} from './api.js';
import {h, act, genomeTile, hrefOf, metres, notice, showError} from './ui.js';

const EVENT_LOG_LENGTH = 12;
const RECONNECT_MS = 1000;

function describe(event) {
  const who = event.actor || 'an Evolve run';
  switch (event.kind) {
    case 'CREATED': return `${who} opened the session`;
    case 'JOINED': return `${event.subject} joined as ${String(event.role).toLowerCase()}`;
    case 'ROLE_CHANGED': return `${event.subject} is now ${String(event.role).toLowerCase()}`;
    case 'LEFT': return event.actor === event.subject ? `${event.subject} left` :
        `${event.actor} removed ${event.subject}`;
    case 'VOTE': return event.value === 0 ? `${who} withdrew a vote on ${event.genome}` :
        `${who} voted ${event.value > 0 ? '+1' : '−1'} on ${event.genome}`;
    case 'PICK': return `${who} ${event.value ? 'picked' : 'unpicked'} ${event.genome}`;
    case 'ADVANCED': return `${who} bred generation ${num(event.generation)}`;
    default: return String(event.kind).toLowerCase();
  }
}

class SessionPage {
  constructor(root, id, signal) {
    this.root = root;
    this.name = `sessions/${id}`;
    this.signal = signal;
    this.lastEvent = 0;
    this.refreshTimer = null;
    this.tiles = new Map();  // genome name -> {tile, tally, up, down, pick}
    this.generation = -1;
  }

  async render() {
    this.session = await call('GetSession', {session: this.name}, {signal: this.signal});
    this.header = h('div', {class: 'page-header'});
    this.members = h('ul', {class: 'plain members', id: 'members'});
    this.log = h('ol', {class: 'event-log', id: 'event-log', 'aria-live': 'polite'});
    this.grid = h('div', {class: 'grid', id: 'brood'});
    this.status = h('p', {class: 'muted', id: 'brood-status'});
    const advance = h('button', {type: 'button', id: 'advance'}, 'Advance: breed the next generation');
    advance.addEventListener('click', () => act(advance, async () => {
      const s = await call('Advance', {session: this.name, expectedGeneration: String(this.generation)});
      notice(`bred generation ${num(s.generation)}`);
      await this.refresh();
    }));
    this.root.append(this.header,
        h('div', {class: 'session-layout'},
          h('section', {'aria-labelledby': 'brood-title'},
            h('div', {class: 'controls'}, h('h2', {id: 'brood-title'}, 'Brood'), advance),
            this.status, this.grid),
          h('aside', {},
            h('h2', {}, 'Members'), this.members,
            h('h2', {}, 'Live'), this.log)));
    this.renderHeader();
    await this.refreshBrood();
    this.watch();
  }

  renderHeader() {
    const s = this.session;
    this.header.replaceChildren(
        h('h1', {}, `Breeding session ${s.name}`),
        h('p', {class: 'muted'}, 'on ', h('a', {href: hrefOf(s.population)}, s.population),
          ` · owner ${s.owner || 'anonymous'} · generation ${num(s.generation)} · `,
          s.picksOnly ? 'breeds from picks only' : `vote weight ${s.voteWeight}`),
        s.joinCode ? h('p', {class: 'join-code'}, 'Join code: ',
            h('code', {id: 'join-code'}, s.joinCode), ' (others join with ',
            h('code', {}, `evo session join ${s.joinCode}`), ' or on their home page) ',
            this.rotateButton()) : null);
    this.members.replaceChildren(...(s.members || []).map(m =>
        h('li', {}, `${m.user || 'anonymous'} · ${String(m.role).toLowerCase()}`)));
  }

  // The owner's "new code": the old code stops admitting anyone at once.
  rotateButton() {
    const rotate = h('button', {type: 'button', id: 'rotate-code'}, 'New code');
    rotate.addEventListener('click', () => act(rotate, async () => {
      this.session = await call('RotateJoinCode', {session: this.name});
      notice('the old join code no longer works');
      this.renderHeader();
    }));
    return rotate;
  }

  tallyText(b) {
    const points = b.points || 0, picks = b.picks || 0;
    return `+${b.upVotes || 0} −${b.downVotes || 0} · ${points} point${Math.abs(points) === 1 ? '' : 's'} · ` +
        `${picks} pick${picks === 1 ? '' : 's'}`;
  }

  // The brood's tiles; a new generation replaces them, the same one only
  // updates tallies (so figures keep animating).
  async refreshBrood() {
    const response = await call('ListBrood', {session: this.name, pageSize: this.session.broodSize || 12},
                                {signal: this.signal});
    const brood = response.brood || [];
    const generation = num(response.generation);
    const same = generation === this.generation && brood.every(b => this.tiles.has(b.genome.name));
    if (!same) {
      this.generation = generation;
      this.tiles.clear();
      this.grid.replaceChildren(...brood.map(b => this.broodTile(b)));
    }
    for (const b of brood) this.updateTile(b);
    const evaluated = brood.filter(b => b.genome.state === 'DONE').length;
    this.status.textContent = `Generation ${generation}: ${brood.length} shown, ${evaluated} evaluated.`;
    this.grid.dataset.generation = String(generation);
  }

  broodTile(b) {
    const name = b.genome.name;
    const tally = h('p', {class: 'tally', 'aria-live': 'polite'});
    const up = h('button', {type: 'button', class: 'vote up', 'aria-label': `vote up ${name}`}, '+1');
    const down = h('button', {type: 'button', class: 'vote down', 'aria-label': `vote down ${name}`}, '−1');
    const pick = h('button', {type: 'button', class: 'vote pick', 'aria-label': `pick ${name}`}, 'pick');
    const entry = {tally, up, down, pick, member: b};
    up.addEventListener('click', () => this.vote(entry, 1, up));
    down.addEventListener('click', () => this.vote(entry, -1, down));
    pick.addEventListener('click', () => act(pick, async () => {
      const picked = !entry.member.myPick;
      await call('Pick', {session: this.name, genome: name, picked});
      notice(`${picked ? 'picked' : 'unpicked'} ${name}`);
      this.scheduleRefresh(0);
    }));
    const tile = genomeTile(b.genome, {extra: [tally, h('div', {class: 'vote-row'}, up, down, pick)]});
    entry.tile = tile;
    this.tiles.set(name, entry);
    return tile;
  }

  // Clicking the vote one already cast withdraws it (value 0).
  vote(entry, value, button) {
    const name = entry.member.genome.name;
    const next = entry.member.myVote === value ? 0 : value;
    return act(button, async () => {
      await call('Vote', {session: this.name, genome: name, value: next});
      notice(next === 0 ? `withdrew your vote on ${name}` : `voted ${next > 0 ? '+1' : '−1'} on ${name}`);
      this.scheduleRefresh(0);
    });
  }

  updateTile(b) {
    const entry = this.tiles.get(b.genome.name);
    if (!entry) return;
    entry.member = b;
    entry.tally.textContent = this.tallyText(b);
    entry.tile.dataset.points = String(b.points || 0);
    entry.up.setAttribute('aria-pressed', String(b.myVote === 1));
    entry.down.setAttribute('aria-pressed', String(b.myVote === -1));
    entry.pick.setAttribute('aria-pressed', String(!!b.myPick));
    const fitness = entry.tile.querySelector('.tile-fitness');
    if (fitness && b.genome.state === 'DONE') fitness.textContent = `fitness ${metres(b.genome.fitness)}`;
    entry.tile.setAttribute('aria-label', `${b.genome.name}, ${b.genome.state === 'DONE' ?
        `fitness ${metres(b.genome.fitness)}` : String(b.genome.state).toLowerCase()}, ${this.tallyText(b)}`);
  }

  scheduleRefresh(ms) {
    if (this.refreshTimer) return;
    this.refreshTimer = setTimeout(async () => {
      this.refreshTimer = null;
      await this.refresh().catch(e => { if (e.name !== 'AbortError') showError(e); });
    }, ms);
  }

  async refresh() {
    this.session = await call('GetSession', {session: this.name}, {signal: this.signal});
    this.renderHeader();
    await this.refreshBrood();
  }

  logEvent(event) {
    const item = h('li', {}, h('time', {}, new Date(event.time || Date.now()).toLocaleTimeString()),
        ' ', describe(event));
    this.log.prepend(item);
    while (this.log.children.length > EVENT_LOG_LENGTH) this.log.lastChild.remove();
  }

  onEvent(event) {
    if (num(event.id) > 0) this.lastEvent = num(event.id);
    switch (event.kind) {
      case 'SNAPSHOT':
        this.lastEvent = num(event.id);
        return;
      case 'PROGRESS': {
        const p = event.progress || {};
        this.status.textContent = `Generation ${num(p.generation)}: ${num(p.evaluated)}/${num(p.members)} ` +
            `evaluated · ${String(p.state).toLowerCase()}`;
        // A generation just finished evaluating: show its fitness.
        const key = `${num(p.generation)}:${num(p.evaluated)}`;
        if (num(p.evaluated) === num(p.members) && this.progressKey !== undefined &&
            key !== this.progressKey) {
          this.scheduleRefresh(100);
        }
        this.progressKey = key;
        return;
      }
      default:
        this.logEvent(event);
        this.scheduleRefresh(50);
    }
  }

  // WatchSession until the page closes, resuming after the last event seen
  // if the stream drops.
  async watch() {
    while (!this.signal.aborted) {
      try {
        await stream('WatchSession', {session: this.name, afterEvent: String(this.lastEvent)},
                     event => this.onEvent(event), {signal: this.signal});
        return;  // ended by the server: we left, or the session was deleted
      } catch (e) {
        if (e.name === 'AbortError' || this.signal.aborted) return;
        if (e.status) {
          showError(e);
          return;
        }
        await new Promise(resolve => setTimeout(resolve, RECONNECT_MS));
      }
    }
  }
}

export async function renderSession(root, [id], signal) {
  await new SessionPage(root, idOf(id), signal).render();
}
