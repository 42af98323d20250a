"""Wall time of the whole benchmark: every method on the default CAEQs test split, over N workers.

Prints figures and asserts nothing (speed is measured here, never in the tests). The issue's bar is
<= 60 s for all nine methods on 40 scenes with 2 workers on a 2-core machine.

    python benchmarks/pipeline_speed.py [--workers 2] [--scenes 40]
"""

from __future__ import annotations

import argparse
import time

from coneqsa.bench.runner import run_episodes
from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method_names


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scenes", type=int, default=40)
    args = ap.parse_args()
    t0 = time.perf_counter()
    ds = generate_dataset("test", args.scenes, 0)
    t_gen = time.perf_counter() - t0
    names = list(method_names())
    run = run_episodes(ds, names, workers=args.workers)
    steps = sum(e.steps for e in run.episodes)
    busy = sum(e.wall_s for e in run.episodes)
    print(f"dataset generation      {t_gen:6.2f} s ({args.scenes} scenes)")
    print(f"episodes                {len(run.episodes)} ({len(names)} methods x {args.scenes} scenes)")
    print(f"wall                    {run.wall_s:6.2f} s on {run.workers} worker(s)")
    print(f"per episode (in worker) {busy / len(run.episodes):6.3f} s")
    print(f"per step (in worker)    {1000 * busy / max(steps, 1):6.2f} ms over {steps} steps")
    for name in names:
        eps = run.by_method(name)
        n = sum(e.steps for e in eps)
        print(f"  {name:14s} {sum(e.wall_s for e in eps):6.2f} s busy, {n:5d} steps")


if __name__ == "__main__":
    main()
