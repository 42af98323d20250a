"""What a team costs to simulate: wall and CPU time per episode at each team size, against one robot.

    python benchmarks/team_cost.py [--scenes 10] [--sizes 1,2,3] [--method coneqsa] [--rounds 2]

One process, one ``Toolkit`` (as a bench worker), the scenes of the default test split. A first pass over
the scenes at every size warms the process's caches (numba, the houses' grids, the simulator's views)
and is not counted; then each round runs every size over the scenes, the sizes in a rotated order per
round. It prints, per size, the mean wall and CPU seconds per episode, steps per episode, CPU ms per
step and the ratio of CPU per episode to one robot's. CPU time is the process's (``time.process_time``):
on a shared machine it moves less than the wall clock.
"""

from __future__ import annotations

import argparse
import statistics
import time

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import resolve
from coneqsa.runtime.embedded import Toolkit, run_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=10)
    ap.add_argument("--sizes", default="1,2,3")
    ap.add_argument("--method", default="coneqsa")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    sizes = [int(x) for x in args.sizes.split(",")]
    scenarios = generate_dataset("test", args.scenes, 0).scenarios
    methods = {n: resolve(args.method).with_robots(n) for n in sizes}
    kit = Toolkit()
    for n in sizes:  # warm-up, not counted
        for sc in scenarios:
            run_scenario(sc, methods[n], toolkit=kit)
    wall: dict[int, list[float]] = {n: [] for n in sizes}
    cpu: dict[int, list[float]] = {n: [] for n in sizes}
    steps: dict[int, int] = dict.fromkeys(sizes, 0)
    for r in range(args.rounds):
        order = sizes[r % len(sizes):] + sizes[:r % len(sizes)]
        for n in order:
            for sc in scenarios:
                w0, c0 = time.perf_counter(), time.process_time()
                res = run_scenario(sc, methods[n], toolkit=kit)
                wall[n].append(time.perf_counter() - w0)
                cpu[n].append(time.process_time() - c0)
                steps[n] += res.steps
    base = statistics.fmean(cpu[sizes[0]])
    print(f"{args.method} on {args.scenes} test scenes, {args.rounds} round(s) after a warm-up")
    print(f"{'N':>2} {'episodes':>8} {'wall s/ep':>9} {'CPU s/ep':>8} {'steps/ep':>8} {'CPU ms/step':>11} "
          f"{'CPU vs N=' + str(sizes[0]):>10}")
    for n in sizes:
        eps = len(cpu[n])
        c = statistics.fmean(cpu[n])
        print(f"{n:>2} {eps:>8} {statistics.fmean(wall[n]):>9.3f} {c:>8.3f} {steps[n] / eps:>8.1f} "
              f"{1000 * sum(cpu[n]) / max(1, steps[n]):>11.2f} {c / base:>9.2f}x")


if __name__ == "__main__":
    main()
