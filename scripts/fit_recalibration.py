"""Fit the reasoner's recalibration curves on validation episodes (``src/coneqsa/data/recalibration.json``).

For each fitted method (``coneqsa``, and the ``coneqsa-world-priors`` bound, whose commonsense differs)
this script generates the validation split (``--split val`` only: the test split is never read), runs the
method with its curves turned off (``agent.recalibration = false``) through ``coneqsa bench``, and
fits one Platt curve per question kind the Parser gave (``reasoning/recalibration.py: fit_platt``) to
the answers whose asked thing was grounded: each answer's confidence against whether it was right. The file records
the splits, seeds, scenes, answers per kind and the code version. It prints each kind's expected
calibration error on the fitting episodes before and after (in sample; ``benchmarks/existence.py`` and
``benchmarks/calibration.py`` measure the test split).

    python scripts/fit_recalibration.py [--scenes 200] [--seeds 0,1,2] [--workers 2] [--keep DIR]

Re-run when the reasoner, the perception profile or the world changes (the fitted curves describe this
reasoner on these houses; `readme_figures.py --check` then tells the README's figures moved).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections import defaultdict
from pathlib import Path

from coneqsa.bench.outdir import code_version
from coneqsa.metrics import results_from_log_file
from coneqsa.metrics_calibration import ScoredAnswer, answer_confidences, expected_calibration_error
from coneqsa.protocol.log import read_log
from coneqsa.reasoning.recalibration import DATA_FILE, fit_platt, setting_key

OUT = Path(__file__).resolve().parents[1] / "src" / "coneqsa" / "data" / DATA_FILE
#: Fitted methods and the setting their curves serve (every method with that perception and commonsense).
FITTED = {"coneqsa": ("realistic", True), "coneqsa-world-priors": ("realistic", "world")}


def _cli(*args: str) -> None:
    cmd = [sys.executable, "-c", "import sys; from coneqsa.cli import main; sys.exit(main())", "-q", *args]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def _method_file(name: str, folder: Path) -> Path:
    """``name``'s method file with its curves off, named ``<name>-raw``."""
    out = subprocess.run([sys.executable, "-c", "import sys; from coneqsa.cli import main; sys.exit(main())",
                          "methods", "show", name, "--toml"], check=True, capture_output=True, text=True).stdout
    lines = []
    for line in out.splitlines():
        if line.startswith("name = "):
            line = f'name = "{name}-raw"'
        elif line.startswith("recalibration = "):
            line = "recalibration = false"
        lines.append(line)
    path = folder / f"{name}-raw.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _samples(bench: Path, method: str) -> dict[str, list[tuple[float, bool]]]:
    """(confidence, right) per parsed kind, of the answers in ``bench`` whose asked thing was grounded."""
    out: dict[str, list[tuple[float, bool]]] = defaultdict(list)
    for log in sorted((bench / "logs" / method).glob("*.jsonl")):
        events = read_log(log)
        parsed = {e.qid: e for e in events if e.type == "question_parsed"}
        conf = answer_confidences(events)
        for r in results_from_log_file(log):
            p = parsed.get(r.qid)
            if r.answer is not None and p is not None and p.object is not None:
                out[p.kind].append((conf[r.qid].confidence, r.correct))
    return out


def _ece(pairs: list[tuple[float, bool]]) -> float:
    value = expected_calibration_error([ScoredAnswer(c, ok) for c, ok in pairs])
    return float("nan") if value is None else value


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=200, help="validation scenes per seed")
    ap.add_argument("--seeds", default="0,1,2", help="validation seeds (comma-separated)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", type=Path, default=None, help="keep the datasets and benches in this folder")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    work = args.keep or Path(tempfile.mkdtemp(prefix="recalibration-"))
    work.mkdir(parents=True, exist_ok=True)
    settings: dict[str, dict[str, dict[str, float | int]]] = {}
    for name, (profile, commonsense) in FITTED.items():
        method_file = _method_file(name, work)
        samples: dict[str, list[tuple[float, bool]]] = defaultdict(list)
        for seed in seeds:
            dataset = work / f"val-{args.scenes}-seed{seed}.json"
            if not dataset.exists():
                _cli("generate", "--split", "val", "--scenes", str(args.scenes), "--seed", str(seed),
                     "--out", str(dataset))
            bench = work / f"{name}-val-seed{seed}"
            _cli("bench", "--dataset", str(dataset), "--methods", str(method_file), "--workers", str(args.workers),
                 "--out", str(bench), "--resume")
            for kind, rows in _samples(bench, f"{name}-raw").items():
                samples[kind].extend(rows)
        table = {}
        before, after = [], []
        for kind, rows in sorted(samples.items()):
            curve = fit_platt([c for c, _ in rows], [ok for _, ok in rows])
            table[kind] = {"slope": round(curve.slope, 6), "intercept": round(curve.intercept, 6), "n": curve.n}
            raw, fitted = rows, [(curve(c), ok) for c, ok in rows]
            before += raw
            after += fitted
            print(f"{name:<22} {kind:<10} n={curve.n:5d} slope {curve.slope:6.3f} intercept {curve.intercept:+.3f}  "
                  f"ECE {_ece(raw):.3f} -> {_ece(fitted):.3f}")
        print(f"{name:<22} all grounded answers n={len(after)}: ECE {_ece(before):.3f} -> {_ece(after):.3f} "
              "(in sample)")
        settings[setting_key(profile, commonsense)] = table
    body = {"fitted_on": {"split": "val", "seeds": seeds, "scenes": args.scenes, "methods": sorted(FITTED),
                          "code_version": code_version(), "script": "scripts/fit_recalibration.py"},
            "settings": settings}
    args.out.write_text(json.dumps(body, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
