#!/usr/bin/python3
"""Breeds walkers on an evod server and prints the best one.

Creates a population (walker2d, size 20, seed 1), evolves it --generations
generations (default 5) while printing each progress message, then prints the
best genome as the last line:

    best genomes/123 fitness 1.234567 genes 0.1,0.25,...

(genes in full precision, fit for `evo genome submit POP --genes ...`).

    /usr/bin/python3 client/python/example.py --server 127.0.0.1:50051 \
        --token "$(evod user add me)"

Run it with Debian's /usr/bin/python3 (python3-grpcio, python3-protobuf).
The generated stubs are looked up as evo_client.py says (--stubs DIR,
$EVO_PY_STUBS, <repo>/build/proto/python, <repo>/build*/proto/python).
Exit codes: 0 ok, 1 the server returned an error (printed as
"example.py: CODE_NAME: message"), 2 bad arguments or no stubs, 130 Ctrl-C
(the run goes on server-side).
"""

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import evo_client  # noqa: E402


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    evo_client.add_connection_args(parser)
    parser.add_argument("--generations", type=int, default=5,
                        help="generations to evolve (default 5)")
    return parser.parse_args()


def run(client, args):
    population = client.create_population(
        "walker2d", size=20, seed=1, display_name="example.py",
        timeout=args.timeout)
    print("created %s: %s, size %d, seed %d" % (
        population.name, population.species, population.size, population.seed),
        flush=True)
    try:
        for progress in client.evolve(population.name, args.generations):
            print(evo_client.format_progress(progress), flush=True)
    except KeyboardInterrupt:
        print("detached; the run goes on (evo watch %s)" % population.name,
              file=sys.stderr)
        return 130
    best = client.best_genome(population.name, timeout=args.timeout)
    if best is None:
        print("example.py: %s has no evaluated genome" % population.name,
              file=sys.stderr)
        return 1
    print("best %s fitness %.6f genes %s" % (
        best.name, best.fitness, evo_client.format_genes(best.genes)))
    return 0


def main():
    return evo_client.run_program("example.py", parse_args(), run)


if __name__ == "__main__":
    sys.exit(main())
