#!/usr/bin/python3
"""Bookkeeping throughput: Optuna (SQLite storage) against evod, side by side.

Both sides do the same near-zero-cost work with 2 worker processes, so what is
measured is the storage and request path, not the objective:

  optuna       Optuna with a fresh SQLite file storage (sqlite:///...); 2
               processes loop ask -> objective (sum of 17 suggest_float in
               [0, 1]) -> tell until --trials trials are told in all.
  evo          a real evod (--workers 2 --insecure-no-auth, fresh database);
               a walker2d population whose settings give the shortest
               evaluation the API allows (1000 steps/s, 0.001 s: one step);
               2 client processes SubmitGenomes random 17-gene genomes, one
               per request ("per-genome", like Optuna's per-trial tell) or
               --batch per request ("batched"); the clock stops when the
               server reports all of them evaluated (GetPopulation polled
               every 2 ms: WatchEvolution sends at most ten states a second).
  evo big      evo alone, batched, --big genomes (100,000).

"database is locked" errors are counted on both sides: Optuna's are caught,
counted and retried; on the evo side any RPC error mentioning "locked" or
"busy", plus the lines of evod's stderr that do. Any other error fails the
run (exit 1). --quick (10 trials, 1,000 genomes, 2,000 big) is the ctest
smoke run; it checks the output, never the timings.

    /usr/bin/python3 tests/bench/optuna_bench.py [--build build] [--quick]

Run with Debian's /usr/bin/python3 (python3-optuna, python3-grpcio).
"""

import argparse
import multiprocessing
import os
import random
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

_REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(_REPO, "client", "python"))

GENES = 17  # walker2d
WORKERS = 2
POLL_S = 0.002
LOCK_WORDS = re.compile(r"locked|busy", re.IGNORECASE)


class BenchError(Exception):
    """A failure that makes the run invalid (not a lock error we count)."""


# ---------------------------------------------------------------------------
# Optuna side


def _optuna_retry(call, locks):
    """call() until it does not fail with "database is locked" (counted)."""
    for _ in range(1000):
        try:
            return call()
        except Exception as e:  # SQLAlchemy wraps sqlite3.OperationalError
            if "database is locked" not in str(e):
                raise
            with locks.get_lock():
                locks.value += 1
    raise BenchError("optuna: database is locked 1000 times in a row")


def _optuna_worker(url, study_name, trials, claimed, locks, told, barrier,
                   errors):
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        study = _optuna_retry(
            lambda: optuna.load_study(study_name=study_name, storage=url), locks)
        barrier.wait()
        while True:
            with claimed.get_lock():
                if claimed.value >= trials:
                    return
                claimed.value += 1
            trial = _optuna_retry(study.ask, locks)
            value = 0.0
            for i in range(GENES):
                value += _optuna_retry(
                    lambda: trial.suggest_float("x%d" % i, 0.0, 1.0), locks)
            _optuna_retry(lambda: study.tell(trial, value), locks)
            with told.get_lock():  # when the last trial was told
                told.value = max(told.value, time.monotonic())
    except Exception as e:
        errors.put("optuna worker: %r" % e)
        barrier.abort()


def run_optuna(tmp, trials):
    """(trials per second, lock errors) of Optuna ask-and-tell."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    url = "sqlite:///" + os.path.join(tmp, "optuna.db")
    optuna.create_study(study_name="bench", storage=url, direction="maximize")
    ctx = multiprocessing.get_context("spawn")
    claimed, locks = ctx.Value("i", 0), ctx.Value("i", 0)
    told = ctx.Value("d", 0.0)  # CLOCK_MONOTONIC is shared by all processes
    barrier, errors = ctx.Barrier(WORKERS + 1), ctx.Queue()
    procs = [ctx.Process(target=_optuna_worker,
                         args=(url, "bench", trials, claimed, locks, told, barrier,
                               errors))
             for _ in range(WORKERS)]
    for p in procs:
        p.start()
    _start_together(barrier, errors, procs)
    start = time.monotonic()
    for p in procs:
        p.join()
    seconds = told.value - start
    _raise_errors(errors, procs)
    study = optuna.load_study(study_name="bench", storage=url)
    complete = [t for t in study.get_trials(deepcopy=False)
                if t.state == optuna.trial.TrialState.COMPLETE]
    if len(complete) != trials:
        raise BenchError("optuna: %d complete trials, expected %d" % (
            len(complete), trials))
    return trials / seconds, locks.value


def _start_together(barrier, errors, procs):
    """Waits at the barrier with the workers; a worker's failure is raised."""
    try:
        barrier.wait(timeout=120)
    except threading.BrokenBarrierError:
        for p in procs:
            p.join(timeout=60)
        _raise_errors(errors, procs)
        raise BenchError("a worker did not reach the start")


def _raise_errors(errors, procs):
    failures = []
    while not errors.empty():
        failures.append(errors.get())
    failures += ["worker exit code %d" % p.exitcode for p in procs if p.exitcode]
    if failures:
        raise BenchError("; ".join(failures))


# ---------------------------------------------------------------------------
# evo side


class Evod:
    """A real evod on 127.0.0.1:0 with a fresh database; stderr kept in a file."""

    def __init__(self, evod, tmp, name):
        self.stderr_path = os.path.join(tmp, name + ".stderr")
        self._stderr = open(self.stderr_path, "wb")
        self.proc = subprocess.Popen(
            [evod, "--db", os.path.join(tmp, name + ".db"),
             "--listen", "127.0.0.1:0", "--workers", str(WORKERS),
             "--insecure-no-auth", "--max-queued-per-user", "1000000"],
            stdout=subprocess.PIPE, stderr=self._stderr)
        line = self.proc.stdout.readline().decode().strip()
        match = re.match(r"evod listening on (\S+)$", line)
        if not match:
            self.stop()
            raise BenchError("evod did not start: %r" % line)
        self.address = match.group(1)

    def stop(self):
        """Stops evod (SIGTERM); returns its stderr lines mentioning locked/busy."""
        if self.proc.poll() is None:
            self.proc.terminate()
            self.proc.wait(timeout=60)
        self.proc.stdout.close()
        self._stderr.close()
        with open(self.stderr_path, errors="replace") as f:
            return [line for line in f if LOCK_WORDS.search(line)]


def _evo_client(address, population, count, batch, seed, barrier, locks, errors):
    import grpc

    import evo_client

    try:
        client = evo_client.connect(address, ready_timeout=30)
        pb = evo_client.pb
        rng = random.Random(seed)
        requests = []
        for first in range(0, count, batch):
            request = pb.SubmitGenomesRequest(population=population)
            for _ in range(min(batch, count - first)):
                request.genomes.add().genes.extend(
                    rng.random() for _ in range(GENES))
            requests.append(request)
        barrier.wait()
        for request in requests:
            try:
                client.stub.SubmitGenomes(request, timeout=60)
            except grpc.RpcError as e:
                if not LOCK_WORDS.search(e.details() or ""):
                    raise
                with locks.get_lock():  # a lock error is counted, not retried
                    locks.value += 1
        client.close()
    except Exception as e:
        errors.put("evo client: %s" % (
            evo_client.error_line(e) if hasattr(e, "code") else repr(e)))
        barrier.abort()
        sys.exit(1)  # a non-zero exit code stops the main process's polling


def _wait_evaluated(client, population, expected, timeout_s, procs=()):
    """Polls GetPopulation until `expected` genomes of generation 0 are done
    (or one of `procs` has failed)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if any(p.exitcode for p in procs):
            return
        latest = client.get_population(population, timeout=30).latest
        if latest.evaluated >= expected:
            if latest.failed or latest.members != expected:
                raise BenchError("evo: %d members, %d failed, expected %d done" % (
                    latest.members, latest.failed, expected))
            return
        time.sleep(POLL_S)
    raise BenchError("evo: %s not evaluated within %d s" % (population, timeout_s))


def run_evo(evod, tmp, name, genomes, batch):
    """(genomes per second, lock errors) through SubmitGenomes on a fresh evod."""
    import evo_client

    server = Evod(evod, tmp, name)
    locks = multiprocessing.get_context("spawn").Value("i", 0)
    try:
        client = evo_client.connect(server.address, ready_timeout=30)
        pb = evo_client.pb
        # The shortest evaluation: steps_per_second at its maximum (1000) and
        # a duration of one step.
        settings = pb.SimulationSettings(steps_per_second=1000, duration_s=0.001)
        population = client.create_population(
            "walker2d", size=2, seed=1, display_name="optuna_bench",
            settings=settings, timeout=30).name
        _wait_evaluated(client, population, 2, 60)
        seconds = _timed_submissions(server.address, population, genomes, batch,
                                     locks, client)
        client.close()
    finally:
        stderr_locks = server.stop()
    return genomes / seconds, locks.value + len(stderr_locks)


def _timed_submissions(address, population, genomes, batch, locks, client):
    ctx = multiprocessing.get_context("spawn")
    barrier, errors = ctx.Barrier(WORKERS + 1), ctx.Queue()
    shares = [genomes // WORKERS + (w < genomes % WORKERS) for w in range(WORKERS)]
    procs = [ctx.Process(target=_evo_client,
                         args=(address, population, shares[w], batch, 100 + w,
                               barrier, locks, errors))
             for w in range(WORKERS)]
    for p in procs:
        p.start()
    _start_together(barrier, errors, procs)
    start = time.monotonic()
    # The clock stops when the server has evaluated them all, not when the
    # client processes have exited (Python's teardown takes ~0.2 s).
    _wait_evaluated(client, population, 2 + genomes, 600, procs)
    seconds = time.monotonic() - start
    for p in procs:
        p.join()
    _raise_errors(errors, procs)
    return seconds


# ---------------------------------------------------------------------------


def parse_args():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default=os.path.join(_REPO, "build"),
                        help="the build directory (evod and the Python stubs)")
    parser.add_argument("--quick", action="store_true",
                        help="smoke run: 10 trials, 1,000 genomes, 2,000 big")
    parser.add_argument("--trials", type=int, default=500)
    parser.add_argument("--genomes", type=int, default=500)
    parser.add_argument("--batch", type=int, default=100,
                        help="genomes per SubmitGenomes in the batched modes")
    parser.add_argument("--big", type=int, default=100000)
    args = parser.parse_args()
    if args.quick:
        args.trials, args.genomes, args.big = 10, 1000, 2000
    return args


def print_table(rows):
    print("%-28s %12s %14s %12s" % ("run", "trials/s", "vs optuna", "lock errors"))
    base = rows[0][1]
    for name, rate, locks in rows:
        print("%-28s %12.1f %13.0fx %12d" % (name, rate, rate / base, locks))


def main():
    args = parse_args()
    evod = os.path.join(args.build, "server", "evod")
    os.environ["EVO_PY_STUBS"] = os.path.join(args.build, "proto", "python")
    tmp = tempfile.mkdtemp(prefix="optuna-bench-")
    try:
        rows = [("optuna (%d trials)" % args.trials,) + run_optuna(tmp, args.trials)]
        rows.append(("evo per-genome (%d)" % args.genomes,) +
                    run_evo(evod, tmp, "per-genome", args.genomes, 1))
        rows.append(("evo batched %d (%d)" % (args.batch, args.genomes),) +
                    run_evo(evod, tmp, "batched", args.genomes, args.batch))
        rows.append(("evo batched %d (%d)" % (args.batch, args.big),) +
                    run_evo(evod, tmp, "big", args.big, args.batch))
    except BenchError as e:
        print("optuna_bench: %s" % e, file=sys.stderr)
        return 1
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print_table(rows)
    evo_locks = sum(locks for _, _, locks in rows[1:])
    if evo_locks:
        print("optuna_bench: %d lock errors on the evo side" % evo_locks,
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
