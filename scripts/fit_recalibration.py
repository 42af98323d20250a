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
    python scripts/fit_recalibration.py --method NAME_OR_FILE [--out FILE.toml]   # a method's own curves

With ``--method`` it fits that one method (a plugin's, a method file) the same way and writes it as a
method file carrying its curves (``[agent.recalibration]``), named ``<name>-calibrated``: a method whose
planner or stopping differs from coneqsa's answers on other evidence, so the shipped curves need not fit it.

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
from coneqsa.methods import AgentSettings, MethodSpec, method, resolve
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


def _raw_method_file(spec: MethodSpec, folder: Path) -> tuple[Path, str]:
    """``spec``'s method file with its curves off, named ``<name>-raw``, and that name."""
    spec = resolve(spec).spec  # every parameter written out, as `coneqsa methods show --toml` prints it
    agent = AgentSettings.model_validate({**spec.agent.model_dump(), "recalibration": False})
    raw = spec.renamed(f"{spec.name}-raw").model_copy(update={"agent": agent})
    path = folder / f"{raw.name}.toml"
    path.write_text(raw.to_toml())
    return path, raw.name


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


def fit_method(spec: MethodSpec, work: Path, seeds: list[int], scenes: int, workers: int) -> dict[str, dict]:
    """One curve per parsed kind for ``spec``, fitted on its raw answers on the validation splits."""
    method_file, raw_name = _raw_method_file(spec, work)
    samples: dict[str, list[tuple[float, bool]]] = defaultdict(list)
    for seed in seeds:
        dataset = work / f"val-{scenes}-seed{seed}.json"
        if not dataset.exists():
            _cli("generate", "--split", "val", "--scenes", str(scenes), "--seed", str(seed), "--out", str(dataset))
        bench = work / f"{spec.name}-val-seed{seed}"
        _cli("bench", "--dataset", str(dataset), "--methods", str(method_file), "--workers", str(workers),
             "--out", str(bench), "--resume")
        for kind, rows in _samples(bench, raw_name).items():
            samples[kind].extend(rows)
    table = {}
    before, after = [], []
    for kind, rows in sorted(samples.items()):
        curve = fit_platt([c for c, _ in rows], [ok for _, ok in rows])
        table[kind] = {"slope": round(curve.slope, 6), "intercept": round(curve.intercept, 6), "n": curve.n}
        fitted = [(curve(c), ok) for c, ok in rows]
        before += rows
        after += fitted
        print(f"{spec.name:<22} {kind:<10} n={curve.n:5d} slope {curve.slope:6.3f} intercept {curve.intercept:+.3f}  "
              f"ECE {_ece(rows):.3f} -> {_ece(fitted):.3f}")
    print(f"{spec.name:<22} all grounded answers n={len(after)}: ECE {_ece(before):.3f} -> {_ece(after):.3f} "
          "(in sample)")
    return table


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=200, help="validation scenes per seed")
    ap.add_argument("--seeds", default="0,1,2", help="validation seeds (comma-separated)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--keep", type=Path, default=None, help="keep the datasets and benches in this folder")
    ap.add_argument("--method", default=None,
                    help="fit this method (a name, a plugin's, or a method file) instead of the shipped settings, "
                         "and write it with its own curves as the method file --out (default <name>-calibrated.toml)")
    ap.add_argument("--out", type=Path, default=None, help=f"where to write (default: the package's {DATA_FILE})")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",") if s.strip()]
    work = args.keep or Path(tempfile.mkdtemp(prefix="recalibration-"))
    work.mkdir(parents=True, exist_ok=True)
    if args.method is not None:
        spec = method(args.method)
        table = fit_method(spec, work, seeds, args.scenes, args.workers)
        agent = AgentSettings.model_validate({**spec.agent.model_dump(), "recalibration": table})
        where = f"its own curves fitted on val seeds {args.seeds} x {args.scenes} scenes (fit_recalibration.py)"
        out = spec.renamed(f"{spec.name}-calibrated", f"{spec.description}; {where}"[:500])
        out = out.model_copy(update={"agent": agent})
        path = args.out or Path(f"{out.name}.toml")
        path.write_text(out.to_toml())
        print(f"wrote {path}: method {out.name}")
        return 0
    settings = {setting_key(profile, commonsense): fit_method(method(name), work, seeds, args.scenes, args.workers)
                for name, (profile, commonsense) in FITTED.items()}
    body = {"fitted_on": {"split": "val", "seeds": seeds, "scenes": args.scenes, "methods": sorted(FITTED),
                          "code_version": code_version(), "script": "scripts/fit_recalibration.py"},
            "settings": settings}
    out = args.out or OUT
    out.write_text(json.dumps(body, indent=1, sort_keys=True) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
