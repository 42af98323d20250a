"""How far each method's answer confidences can be trusted: ECE, Brier score and the direct answers' accuracy.

Recomputed from a bench folder's episode logs alone (each ``answered`` event's confidence against the
``question_arrived`` truth; direct: settled by the Finishing Module from memory, a ``directly_answered``
event, with no step of its own), so it reads a folder written before summary.json had a calibration block.
Without a folder it runs the default bench (the realistic test split, seed 0, realistic perception) first.
Prints per method: answers, ECE (10 equal-width bins), Brier score, accuracy, mean confidence, the direct
answers' number and accuracy against the method's ``tau_direct``; then one method's reliability bins and the
figures issue 19 sets targets for (coneqsa: ECE at most 0.05; direct answers' accuracy at least tau_direct).

Run: ``python benchmarks/calibration.py [DIR] [--scenes N] [--workers W] [--method NAME]``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from coneqsa.bench.tables import direct_threshold
from coneqsa.errors import ConEQsAError
from coneqsa.methods import resolve
from coneqsa.metrics import question_results, split_scenarios
from coneqsa.metrics_calibration import (
    ScoredAnswer,
    answer_confidences,
    calibrated_ece_draws,
    calibrated_ece_range,
    calibration,
    scored_answers,
)
from coneqsa.protocol import read_log

#: Issue 19's target for coneqsa's expected calibration error on the realistic test split.
ECE_TARGET = 0.05


def folder_answers(root: Path) -> dict[str, list[ScoredAnswer]]:
    """Each method's scored answers, from ``root/logs/<method>/<scenario>.jsonl``, in summary.json's order."""
    order = list(json.loads((root / "summary.json").read_text(encoding="utf-8"))) if (root / "summary.json").is_file() \
        else sorted(p.name for p in (root / "logs").iterdir() if p.is_dir())
    out = {}
    for method in order:
        scored = []
        for log in sorted((root / "logs" / method).glob("*.jsonl")):
            for events in split_scenarios(read_log(log)):
                conf = {(log.stem, q): c for q, c in answer_confidences(events).items()}
                scored += scored_answers(question_results(events, scenario=log.stem), conf)
        out[method] = scored
    return out


def tau_of(method: str, root: Path) -> float | None:
    """The method's ``tau_direct``: its built-in or plugin spec's, else summary.json's record of it."""
    try:
        return direct_threshold(resolve(method))
    except ConEQsAError:
        block = json.loads((root / "summary.json").read_text(encoding="utf-8")).get(method, {}).get("calibration", {})
        return block.get("tau_direct")


def _share_at_most(answers: list[ScoredAnswer], bound: float) -> float:
    """Share of a perfectly calibrated method's redrawn ECEs (same confidences) that are at most ``bound``."""
    eces = calibrated_ece_draws([a.confidence for a in answers])
    return sum(e <= bound for e in eces) / len(eces)


def _f(v: float | None) -> str:
    return "    —" if v is None else f"{v:.3f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", type=Path, help="a bench output folder (default: run the default bench)")
    ap.add_argument("--scenes", type=int, default=40, help="scenes of the default bench when it is run")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--method", default="coneqsa", help="whose reliability bins to print")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        root = args.folder
        if root is None:
            root = Path(tmp) / "bench"
            subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "bench", "--out", str(root), "--scenes",
                            str(args.scenes), "--workers", str(args.workers), "--format", "csv"],
                           check=True, stdout=subprocess.DEVNULL)
        manifest = json.loads((root / "manifest.json").read_text(encoding="utf-8"))
        answers = folder_answers(root)
    cal = {m: calibration(a) for m, a in answers.items()}
    ds = manifest["dataset"]
    print(f"bench {root}: dataset {ds['name']} ({ds['scenarios']} scenes), seed {manifest['seed']}, "
          f"code {manifest.get('code_version')}")
    print("ECE: 10 equal-width confidence bins, weighted by count; Brier: the chosen answer's confidence against "
          "0/1 correctness; direct: settled from memory, no step of its own")
    print(f"{'method':24} {'n':>4} {'ECE':>6} {'Brier':>6} {'Acc':>6} {'conf':>6} {'dir n':>5} {'dir Acc':>7} "
          f"{'dir conf':>8} {'tau':>5} {'Acc>=tau':>8}")
    taus = {}
    for m, c in cal.items():
        tau = taus[m] = tau_of(m, root)
        ok = "" if tau is None or c.direct_accuracy is None else "yes" if c.direct_accuracy >= tau else "no"
        print(f"{m:24} {c.n:4d} {_f(c.ece):>6} {_f(c.brier):>6} {_f(c.accuracy):>6} {_f(c.confidence):>6} "
              f"{c.direct_n:5d} {_f(c.direct_accuracy):>7} {_f(c.direct_confidence):>8} "
              f"{'—' if tau is None else f'{tau:.2f}':>5} {ok:>8}")
    c = cal.get(args.method)
    if c is None:
        print(f"no method {args.method!r} in {root}")
        return 1
    print(f"\n{args.method}: reliability bins (answers, mean confidence, accuracy, gap = accuracy - confidence)")
    for b in c.bins:
        gap = "" if b.n == 0 else f"{b.accuracy - b.confidence:+.3f}"  # type: ignore[operator]
        print(f"  [{b.lo:.1f}, {b.hi:.1f}{']' if b.hi == 1.0 else ')'}  n {b.n:4d}  conf {_f(b.confidence)}  "
              f"acc {_f(b.accuracy)}  {gap}")
    print(f"  after exploring: n {c.explored_n}, accuracy {_f(c.explored_accuracy)}, mean confidence "
          f"{_f(c.explored_confidence)}")
    band = calibrated_ece_range([a.confidence for a in answers[args.method]])
    if band is not None:
        print(f"  a perfectly calibrated method with these {c.n} confidences would measure ECE {band[0]:.3f} "
              f"(95 % of 2000 redraws in [{band[1]:.3f}, {band[2]:.3f}]); it would meet ECE <= {ECE_TARGET} in "
              f"{_share_at_most(answers[args.method], ECE_TARGET):.0%} of them")
    tau = taus[args.method]
    print(f"\ntargets (issue 19): {args.method} ECE {_f(c.ece)} (at most {ECE_TARGET}: "
          f"{'met' if c.ece is not None and c.ece <= ECE_TARGET else 'not met'}); direct answers' accuracy "
          f"{_f(c.direct_accuracy)} over {c.direct_n} (at least tau_direct {tau}: "
          f"{'met' if tau is not None and c.direct_accuracy is not None and c.direct_accuracy >= tau else 'not met'})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
