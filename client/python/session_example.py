#!/usr/bin/python3
"""Breeds walkers by vote in a session, then publishes and branches the best.

Creates a population (walker2d, size 8, seed 3), opens a breeding session on it
and follows the session's event stream on a second thread while it votes +1 on
the brood's first genome and -1 on its last and advances --generations
generations (default 2). Then it publishes the best genome of the newest
generation to the gallery and branches a new population from the entry.
Prints one line per step:

    session sessions/1 on populations/1
    generation 0: voted +1 genomes/3, -1 genomes/10, advanced
    ...
    events SNAPSHOT VOTE VOTE ADVANCED VOTE VOTE ADVANCED
    published gallery/1 genomes/21 fitness 1.234567
    branched populations/2 from gallery/1, size 8

    /usr/bin/python3 client/python/session_example.py --server 127.0.0.1:50051

Run it with Debian's /usr/bin/python3, as example.py. Exit codes: 0 ok, 1 the
server returned an error, 2 bad arguments or no stubs.
"""

import argparse
import os
import sys
import threading

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import evo_client  # noqa: E402


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    evo_client.add_connection_args(parser)
    parser.add_argument("--generations", type=int, default=2,
                        help="generations to breed by vote (default 2)")
    return parser.parse_args()


def follow(client, session, generations, timeout, kinds, watching):
    """Collects event kinds until the last ADVANCED (bounded by timeout);
    sets `watching` once the SNAPSHOT is in, so no later event is missed."""
    pb = evo_client.pb
    for event in client.watch_session(session, timeout=timeout):
        if event.kind == pb.PROGRESS:
            continue
        kinds.append(pb.SessionEventKind.Name(event.kind))
        watching.set()
        if event.kind == pb.ADVANCED and event.generation >= generations:
            return


def wait_evaluated(client, population, timeout):
    for _ in client.watch(population, timeout=timeout):
        pass


def run(client, args):
    t = args.timeout
    population = client.create_population(
        "walker2d", size=8, seed=3, display_name="session_example.py", timeout=t)
    session = client.create_session(population.name, vote_weight=1, timeout=t)
    print("session %s on %s" % (session.name, population.name), flush=True)
    kinds, watching = [], threading.Event()
    watcher = threading.Thread(
        target=follow,
        args=(client, session.name, args.generations, t, kinds, watching))
    watcher.start()
    if not watching.wait(t):
        print("session_example.py: no SNAPSHOT from WatchSession", file=sys.stderr)
        return 1
    for generation in range(args.generations):
        wait_evaluated(client, population.name, t)
        brood = list(client.brood(session.name, timeout=t))
        first, last = brood[0].genome.name, brood[-1].genome.name
        client.vote(session.name, first, +1, timeout=t)
        client.vote(session.name, last, -1, timeout=t)
        client.advance(session.name, generation, timeout=t)
        print("generation %d: voted +1 %s, -1 %s, advanced" % (
            generation, first, last), flush=True)
    watcher.join(t)
    print("events " + " ".join(kinds), flush=True)
    wait_evaluated(client, population.name, t)
    best = client.best_genome(population.name, generation=args.generations,
                              timeout=t)
    entry = client.publish(best.name, "session_example.py's best", timeout=t)
    print("published %s %s fitness %.6f" % (
        entry.name, entry.genome.name, entry.genome.fitness), flush=True)
    listed = [e.name for e in client.gallery(timeout=t)]
    if entry.name not in listed:
        print("session_example.py: %s is not in the gallery" % entry.name,
              file=sys.stderr)
        return 1
    branch = client.branch(entry.name, seed=5, timeout=t)
    print("branched %s from %s, size %d" % (branch.name, entry.name, branch.size))
    return 0


def main():
    return evo_client.run_program("session_example.py", parse_args(), run)


if __name__ == "__main__":
    sys.exit(main())
