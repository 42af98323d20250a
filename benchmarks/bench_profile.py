"""Where an episode's time goes: one or more methods on the first N test scenes, in this process.

Prints the per-step time unprofiled, then (``--profile``) the top functions by cumulative time.
Asserts nothing: speed is measured here, never in the tests.

    python benchmarks/bench_profile.py [--methods coneqsa] [--scenes 40] [--profile] [--top 40]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import time

from coneqsa.bench.runner import run_episodes
from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method_names


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--methods", default="coneqsa", help="comma-separated, or 'all'")
    ap.add_argument("--scenes", type=int, default=40)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--top", type=int, default=40)
    ap.add_argument("--sort", default="cumulative")
    args = ap.parse_args()
    names = list(method_names()) if args.methods == "all" else args.methods.split(",")
    ds = generate_dataset("test", args.scenes, 0)
    prof = cProfile.Profile() if args.profile else None
    t0, c0 = time.perf_counter(), time.process_time()
    if prof:
        prof.enable()
    run = run_episodes(ds, names, workers=1)
    if prof:
        prof.disable()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    steps = sum(e.steps for e in run.episodes)
    print(f"{len(run.episodes)} episodes, {steps} steps, {wall:.2f} s, {1000 * wall / max(steps, 1):.2f} ms/step "
          f"(CPU {cpu:.2f} s, {1000 * cpu / max(steps, 1):.2f} ms/step)")
    for name in names:
        eps = run.by_method(name)
        n = sum(e.steps for e in eps)
        busy = sum(e.wall_s for e in eps)
        print(f"  {name:24s} {busy:6.2f} s, {n:5d} steps, {1000 * busy / max(n, 1):5.2f} ms/step")
    if prof:
        pstats.Stats(prof).sort_stats(args.sort).print_stats(args.top)


if __name__ == "__main__":
    main()
