"""Existence from evidence and calibrated confidence: coneqsa against the text-only guesser.

Runs (or reads) a bench of ``coneqsa`` and ``prior-only`` on the default realistic test split and prints:
existence accuracy of both with the paired bootstrap interval of the difference over scenes
(``metrics.paired_bootstrap_diff``), the "Yes" rate of each method's existence answers against the
truth's, a quick expected calibration error of every answer of coneqsa (10 equal-width bins of the
answer's confidence against its correctness; a local function until ``metrics`` has one), per kind,
and the accuracy of coneqsa's direct answers from memory against ``tau_direct``.

Run: ``python benchmarks/existence.py [--scenes N] [--workers W] [--from DIR]`` (``--from``: a bench
folder holding both methods' logs, e.g. ``runs/bench``; else a fresh bench goes to a temporary folder).
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

from coneqsa.dataset.schema import LETTERS
from coneqsa.metrics import QuestionResult, paired_bootstrap_diff, results_from_log_file
from coneqsa.metrics_calibration import AnswerConfidence, ScoredAnswer, answer_confidences, expected_calibration_error
from coneqsa.modules.finishing import FinishingConfig
from coneqsa.protocol.log import read_log

METHODS = ("coneqsa", "prior-only")


def quick_ece(pairs: list[tuple[float, bool]]) -> float:
    """The package's ECE (10 equal-width bins) of (confidence, correct) pairs; nan with none."""
    ece = expected_calibration_error([ScoredAnswer(c, ok) for c, ok in pairs])
    return float("nan") if ece is None else ece


def _choices(folder: Path) -> dict[str, tuple[str, ...]]:
    import json

    data = json.loads((folder / "dataset.json").read_text())
    return {q["id"]: tuple(q["choices"]) for sc in data["scenarios"] for q in sc["questions"]}


def _is_yes(letter: str | None, choices: tuple[str, ...]) -> bool:
    if letter is None or letter not in LETTERS:
        return False
    return choices[LETTERS.index(letter)].strip().lower().startswith("yes")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=None, help="scenes of the test split (default: all 40)")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--from", dest="source", type=Path, default=None, help="an existing bench folder")
    args = ap.parse_args()
    folder = args.source
    if folder is None:
        folder = Path(tempfile.mkdtemp(prefix="existence-")) / "bench"
        cmd = [sys.executable, "-c", "import sys; from coneqsa.cli import main; sys.exit(main())", "-q", "bench",
               "--methods", ",".join(METHODS), "--workers", str(args.workers), "--out", str(folder)]
        if args.scenes:
            cmd += ["--scenes", str(args.scenes)]
        subprocess.run(cmd, check=True)
    choices = _choices(folder)
    results: dict[str, list[QuestionResult]] = {}
    conf: dict[str, dict[str, AnswerConfidence]] = {}
    for m in METHODS:
        results[m], conf[m] = [], {}
        for log in sorted((folder / "logs" / m).glob("*.jsonl")):
            results[m].extend(results_from_log_file(log))
            conf[m].update(answer_confidences(read_log(log)))
    ex = {m: [r for r in results[m] if r.category == "existence"] for m in METHODS}
    print(f"bench folder: {folder}; {len({r.scenario for r in results['coneqsa']})} scenes")
    for m in METHODS:
        acc = sum(r.correct for r in ex[m]) / max(len(ex[m]), 1)
        yes = sum(_is_yes(r.answer, choices[r.qid]) for r in ex[m]) / max(len(ex[m]), 1)
        print(f"{m:<11} existence acc {acc:.3f} over {len(ex[m])} questions; says Yes {yes:.3f}")
    truth_yes = sum(_is_yes(r.truth, choices[r.qid]) for r in ex["coneqsa"]) / max(len(ex["coneqsa"]), 1)
    print(f"truth       says Yes {truth_yes:.3f}")
    d, lo, hi = paired_bootstrap_diff(ex["coneqsa"], ex["prior-only"], "acc", n_resamples=2000)
    print(f"existence acc coneqsa - prior-only: {d:+.3f} [{lo:+.3f}, {hi:+.3f}] (paired bootstrap over scenes, 95%)")
    for m in METHODS:
        pairs = [(conf[m][r.qid].confidence, r.correct) for r in results[m] if r.answer is not None]
        print(f"{m:<11} ECE (10 bins) all answers {quick_ece(pairs):.3f} (n={len(pairs)}, "
              f"mean conf {sum(c for c, _ in pairs) / max(len(pairs), 1):.3f}, "
              f"acc {sum(ok for _, ok in pairs) / max(len(pairs), 1):.3f})")
        by_kind: dict[str, list[tuple[float, bool]]] = defaultdict(list)
        for r in results[m]:
            if r.answer is not None:
                by_kind[r.category].append((conf[m][r.qid].confidence, r.correct))
        print("    by kind: " + ", ".join(
            f"{k} {quick_ece(v):.3f} (conf {sum(c for c, _ in v) / len(v):.2f} acc {sum(o for _, o in v) / len(v):.2f})"
            for k, v in sorted(by_kind.items())))
    tau = FinishingConfig().tau_direct
    direct = [r for r in results["coneqsa"] if r.direct and conf["coneqsa"][r.qid].from_memory]
    dacc = sum(r.correct for r in direct) / len(direct) if direct else float("nan")
    print(f"coneqsa direct answers from memory: {len(direct)}, accuracy {dacc:.3f} (tau_direct {tau:g})")
    rows = [("coneqsa", r.qid, r.category, conf["coneqsa"][r.qid].confidence, r.correct)
            for r in results["coneqsa"] if r.answer is not None]
    with open(folder / "confidence.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([("method", "qid", "category", "confidence", "correct"), *rows])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
