"""Where the bench's main process spends its time: wall and CPU (this process alone) at each phase of one
``coneqsa bench`` run, then the run's wall and the CPU of every process.

The phases: the command line and the dataset generator imported, the dataset generated (the houses
built in worker processes, the options checked and the episode code imported meanwhile), the episode
pool started (output folder begun), the first and the last episode back, the end. Between "pool" and
"last episode" the main process should idle; its CPU there competes with the workers for the cores. The
step from the next to last group to the last is about how long one worker waited for the other at the end.
Asserts nothing: speed is measured here, never in the tests.

    python benchmarks/bench_serial.py [coneqsa bench options, e.g. --workers 2 --methods coneqsa,oracle]

The options default to ``-q bench --workers 2 --out /tmp/bench-serial --force`` (the nine-method set of
issue 7 with ``--methods nine``).
"""

from __future__ import annotations

import multiprocessing.context
import multiprocessing.pool
import os
import resource
import sys
import time

NINE = "coneqsa,explore-eqa,memory-eqa,wo-priority,wo-urgency,wo-scope,wo-reward,wo-dependency,oracle"


def main() -> None:
    t0, c0 = time.perf_counter(), time.process_time()
    marks: list[tuple[str, float, float]] = []

    def mark(what: str) -> None:
        marks.append((what, time.perf_counter() - t0, time.process_time() - c0))

    import coneqsa.cli as cli
    import coneqsa.dataset.generator as gen

    mark("cli and generator imported")
    generate = gen.generate_dataset

    def timed_generate(*args, **kwargs):
        ds = generate(*args, **kwargs)
        mark("dataset generated")
        return ds

    gen.generate_dataset = timed_generate  # the bench command imports it from the module when it runs
    pool = multiprocessing.context.BaseContext.Pool

    def timed_pool(self, *args, **kwargs):
        mark("episode pool starting")
        return pool(self, *args, **kwargs)

    multiprocessing.context.BaseContext.Pool = timed_pool
    nxt = multiprocessing.pool.IMapIterator.next
    seen = [0]
    back: list[tuple[float, float]] = []  # when each group of episodes came back

    def timed_next(self, timeout=None):
        try:
            got = nxt(self, timeout)
        except StopIteration:
            if len(back) > 1:
                marks.append(("next to last group back", *back[-2]))
            mark("last episode back")
            raise
        seen[0] += 1
        back.append((time.perf_counter() - t0, time.process_time() - c0))
        if seen[0] == 1:
            mark("first episode back")
        return got

    multiprocessing.pool.IMapIterator.next = timed_next  # type: ignore[method-assign]
    multiprocessing.pool.IMapIterator.__next__ = timed_next  # type: ignore[method-assign]
    args = sys.argv[1:] or ["-q", "bench", "--workers", "2", "--out", "/tmp/bench-serial", "--force"]
    args = [NINE if a == "nine" else a for a in args]
    out = open(os.devnull, "w")  # noqa: SIM115 - the tables are not what is measured
    stdout, sys.stdout = sys.stdout, out
    try:
        cli.main(args)
    except SystemExit as exc:
        if exc.code:
            raise
    finally:
        sys.stdout = stdout
        mark("end")
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"{'phase':30s} {'wall s':>8s} {'main cpu s':>10s}  (since start; the step since the previous)")
    last_w = last_c = 0.0
    for what, w, c in marks:
        print(f"{what:30s} {w:8.3f} {c:10.3f}  (+{w - last_w:.3f} wall, +{c - last_c:.3f} cpu)")
        last_w, last_c = w, c
    print(f"workers and house builders: {children.ru_utime + children.ru_stime:.2f} s cpu; "
          f"main: {marks[-1][2]:.2f} s cpu; wall {marks[-1][1]:.2f} s; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
