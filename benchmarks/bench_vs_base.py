"""The default bench's time on this tree against another checkout (the previous release), alternated.

    python benchmarks/bench_vs_base.py --base /path/to/old/checkout [--rounds 3] [-- extra bench options]

Each round runs ``coneqsa -q bench --workers 2`` once with each tree's ``src`` first on the path (same
Python, same installed dependencies), alternating which goes first, and prints wall and CPU seconds
(the bench process and its workers) per run, then the best and median of each. The outputs of the two
trees are compared too (``summary.json`` and every log byte for byte): a speed-up that changes results
is not one.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1]


def _run(tree: Path, out: Path, extra: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of one bench of ``tree`` into ``out`` (CPU: this child and its workers)."""
    env = {**os.environ, "PYTHONPATH": str(tree / "src")}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "bench", "--workers", "2", "--out", str(out),
                    "--force", *extra], env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _same(a: Path, b: Path) -> list[str]:
    """The output files that differ between two bench folders (summary, questions and every log)."""
    names = ["summary.json", "questions.csv", "intervals.json"]
    logs = sorted(p.relative_to(a) for p in (a / "logs").rglob("*.jsonl"))
    other = sorted(p.relative_to(b) for p in (b / "logs").rglob("*.jsonl"))
    if logs != other:
        return ["logs/ (other files)"]
    return [str(n) for n in [*map(Path, names), *logs] if (a / n).read_bytes() != (b / n).read_bytes()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", type=Path, required=True, help="the other checkout (its src/ is put on the path)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("extra", nargs="*", help="options passed on to `coneqsa bench` (after --)")
    args = ap.parse_args()
    trees = {"base": args.base.resolve(), "this": HERE}
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            order = list(trees) if r % 2 == 0 else list(reversed(trees))
            for name in order:
                wall, cpu = _run(trees[name], Path(tmp) / name, args.extra)
                times[name].append((wall, cpu))
                load = os.getloadavg()[0]
                print(f"round {r + 1} {name:4s}: {wall:6.2f} s wall, {cpu:6.2f} s CPU (load {load:.1f})", flush=True)
        differ = _same(Path(tmp) / "base", Path(tmp) / "this")
    for name, rows in times.items():
        walls, cpus = [w for w, _ in rows], [c for _, c in rows]
        print(f"{name:4s}: wall best {min(walls):.2f} median {statistics.median(walls):.2f} s; "
              f"CPU best {min(cpus):.2f} median {statistics.median(cpus):.2f} s")
    print("outputs: identical" if not differ else f"outputs differ: {', '.join(differ[:10])}")


if __name__ == "__main__":
    main()
