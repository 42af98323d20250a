"""The same houses and questions on the built-in simulator and in habitat-sim, per method, with timings.

Needs habitat_sim: ``scripts/habitat/real_sim.sh run python benchmarks/habitat_episodes.py --out runs/hab``.
It writes the first ``--scenes`` scenarios of the generated test split to ``OUT/dataset.json``, runs
``coneqsa bench --env builtin`` and ``coneqsa bench --env habitat`` on it with ``--methods`` (the built-in
camera in both), prints each method's summary on both and the difference, the steps and the median
seconds per episode (the first episodes of a fresh process include numba compiling its kernels), how
many questions got the same answer, and draws one episode on each (``coneqsa show``) into ``OUT/figures/``,
and both in one picture. The questions' ``max_steps`` are the built-in scene's budget in both runs.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path
from statistics import mean, median

from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.io import save_dataset

METRICS = ("acc", "dar", "ns", "nuwl_exact")


def _bench(env: str, dataset: Path, methods: str, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "bench", "--env", env, "--dataset", str(dataset),
                    "--methods", methods, "--out", str(out), "--force", "--format", "json"],
                   check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _episodes(out: Path, name: str) -> dict[str, dict]:
    return {p.stem: json.loads(p.read_text()) for p in sorted((out / "episodes" / name).glob("*.json"))}


def _answers(out: Path) -> dict[tuple[str, str, str], tuple[str, str]]:
    rows = (out / "questions.csv").read_text().splitlines()
    head = rows[0].split(",")
    col = {k: head.index(k) for k in ("method", "scenario", "qid", "answer", "correct")}
    return {(r[col["method"]], r[col["scenario"]], r[col["qid"]]): (r[col["answer"]], r[col["correct"]])
            for r in (line.split(",") for line in rows[1:])}


def _steps(log: Path) -> list[tuple[list[float], list[float]]]:
    """(pose, target) of every step of an episode log."""
    rows = (json.loads(line) for line in log.read_text().splitlines())
    return [(r["pose"], r["target"]) for r in rows if r["type"] == "step_taken"]


def _first_difference(a: list, b: list, tol_m: float = 0.01, tol_rad: float = 0.01) -> str:
    """The first step (1-based) where two runs of an episode differ, and in what: the target the agent chose,
    else the position it reached, else its heading (more than ``tol_m`` / ``tol_rad``)."""
    for k, ((pa, ta), (pb, tb)) in enumerate(zip(a, b, strict=False), start=1):
        turn = abs(math.remainder(pa[2] - pb[2], math.tau))
        if max(abs(ta[0] - tb[0]), abs(ta[1] - tb[1])) > tol_m:
            return f"{k} target"
        if max(abs(pa[0] - pb[0]), abs(pa[1] - pb[1])) > tol_m:
            return f"{k} position"
        if turn > tol_rad:
            return f"{k} heading ({math.degrees(turn):.1f} deg)"
    return "none" if len(a) == len(b) else f"{min(len(a), len(b)) + 1} (one run ended)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3)
    ap.add_argument("--methods", default="coneqsa,explore-eqa")
    ap.add_argument("--out", type=Path, default=Path("runs/habitat-vs-builtin"))
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    ds = generate_dataset("test", n_scenes=args.scenes, seed=0)
    data = args.out / "dataset.json"
    save_dataset(ds, data)
    walls = {env: _bench(env, data, args.methods, args.out / env) for env in ("builtin", "habitat")}
    summaries = {env: json.loads((args.out / env / "summary.json").read_text()) for env in walls}
    answers = {env: _answers(args.out / env) for env in walls}
    print(f"{args.scenes} houses of the generated test split, methods {args.methods}; bench wall time: "
          + ", ".join(f"{env} {s:.1f} s" for env, s in walls.items()))
    print("| method | world | " + " | ".join(METRICS) + " | steps / episode | s / episode (median) |")
    print("| --- | --- | " + " | ".join("---:" for _ in METRICS) + " | ---: | ---: |")
    for name in args.methods.split(","):
        for env in walls:
            s, eps = summaries[env][name], list(_episodes(args.out / env, name).values())
            steps, secs = mean(e["steps"] for e in eps), median(e["wall_s"] for e in eps)
            cells = " | ".join(f"{s[m]:.3f}" for m in METRICS)
            print(f"| {name} | {env} | {cells} | {steps:.1f} | {secs:.2f} |")
        diff = {m: summaries["habitat"][name][m] - summaries["builtin"][name][m] for m in METRICS}
        print(f"| {name} | habitat - builtin | " + " | ".join(f"{diff[m]:+.3f}" for m in METRICS) + " | | |")
    keys = sorted(answers["builtin"])
    same = sum(answers["builtin"][k][0] == answers["habitat"].get(k, ("?",))[0] for k in keys)
    print(f"same answer on both worlds: {same} of {len(keys)} questions")
    for name in args.methods.split(","):
        b, h = _episodes(args.out / "builtin", name), _episodes(args.out / "habitat", name)
        print(f"{name}: steps per scenario, builtin / habitat: "
              + ", ".join(f"{sid} {b[sid]['steps']}/{h[sid]['steps']}" for sid in sorted(b)))
        firsts = {sid: (_first_difference(_steps(args.out / "builtin" / "logs" / name / f"{sid}.jsonl"),
                                          _steps(args.out / "habitat" / "logs" / name / f"{sid}.jsonl")))
                  for sid in sorted(b)}
        print(f"{name}: first step that differs (target, position by over 1 cm, heading by over 0.01 rad): "
              + ", ".join(f"{sid} {k}" for sid, k in firsts.items()))
    figures = args.out / "figures"
    figures.mkdir(exist_ok=True)
    first = ds.scenarios[0].id
    method = args.methods.split(",")[0]
    pngs = []
    for env in walls:
        pngs.append(figures / f"{first}-{method}-{env}.png")
        subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "show",
                        str(args.out / env / "logs" / method / f"{first}.jsonl"), "--dataset", str(data),
                        "--out", str(pngs[-1])], check=True)
    both = figures / f"{first}-{method}-builtin-over-habitat.png"
    _stack(pngs, both, [f"{env}: coneqsa bench --env {env}" for env in walls])
    print(f"figures: {', '.join(str(p) for p in pngs)}; both, built-in above Habitat: {both}")


def _stack(pngs: list[Path], out: Path, labels: list[str]) -> None:
    """The figures one above the other, in one PNG, each labelled at its top left."""
    from PIL import Image, ImageDraw, ImageFont

    images = [Image.open(p).convert("RGB") for p in pngs]
    width = max(i.width for i in images)
    canvas = Image.new("RGB", (width, sum(i.height for i in images)), "white")
    draw, font = ImageDraw.Draw(canvas), ImageFont.load_default(size=28)
    y = 0
    for image, label in zip(images, labels, strict=True):
        canvas.paste(image, (0, y))
        draw.text((20, y + 12), label, fill="black", font=font)
        y += image.height
    canvas.save(out, optimize=True)


if __name__ == "__main__":
    main()
