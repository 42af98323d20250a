"""Score a bench run and write it out: Tables I and II with bootstrap intervals (Table II for the tuned and the
paper's weights, each row with its paired difference to the full method: ``paired.json``), summary.json,
questions.csv.

Everything is computed from the episode logs through ``coneqsa.metrics``; the logs are written too
(``DIR/logs/<method>/<scenario>.jsonl``) so that any number here can be recomputed from them.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass
from pathlib import Path

from rich import box
from rich.console import Console
from rich.table import Table

from coneqsa.bench.model_calls import model_call_summary
from coneqsa.bench.outdir import atomic_write_text
from coneqsa.bench.paired import IDENTICAL_NOTE, PAIRED_METRICS, PairedRow, paired_json, paired_rows
from coneqsa.bench.runner import BenchRun, log_text
from coneqsa.dataset.io import dump_dataset
from coneqsa.dataset.schema import DUMMY_CHOICE, Dataset
from coneqsa.errors import writing
from coneqsa.methods import BOUNDS, FLOORS, TABLE_I, TABLE_II, TABLE_II_PAPER, identical_by_construction
from coneqsa.metrics import ROW_FIELDS, QuestionResult, Summary, bootstrap_ci, summarize
from coneqsa.metrics_calibration import Calibration, calibration, scored_answers

__all__ = ["FORMATS", "MethodScore", "calibration_table", "chance_accuracy", "direct_threshold", "format_calibration",
           "format_scores", "paired_groups", "print_tables", "score_run", "write_outputs"]

_SHOWN = (("acc", "Acc ↑"), ("dar", "DAR ↑"), ("dar_on_arrival", "DAR-arrival ↑"), ("ns", "NS ↓"), ("nuwl", "NUWL ↓"),
          ("nuwl_printed", "NUWL-printed ↓"), ("nuwl_exact", "NUWL-exact ↓"))
#: Headers for a narrow terminal (below ``_WIDE`` columns), where each cell is the value over its interval.
_SHORT = {"dar_on_arrival": "DAR@arr ↑", "nuwl_printed": "NUWL-p ↓", "nuwl_exact": "NUWL-x ↓"}


@dataclass(frozen=True, slots=True)
class MethodScore:
    method: str
    summary: Summary
    intervals: dict[str, tuple[float, float]]
    results: tuple[QuestionResult, ...]
    steps: int
    wall_s: float
    #: The answers' calibration (``metrics_calibration``); None where it was not measured.
    calibration: Calibration | None = None
    #: The confidence at which the method's Finishing Module answers from memory; None without one.
    tau_direct: float | None = None


def direct_threshold(method) -> float | None:  # a ResolvedMethod
    """``tau_direct`` of a resolved method's Finishing Module: None without one (the sequential baselines)
    or when its settle rule (a plugin's) has no such parameter."""
    if not method.finishing:
        return None
    tau = getattr(method.params("finishing"), "tau_direct", None)
    return float(tau) if isinstance(tau, int | float) and not isinstance(tau, bool) else None


def score_run(run: BenchRun, methods: list[str], *, n_resamples: int = 1000, seed: int = 0,
              tau_direct: dict[str, float | None] | None = None) -> list[MethodScore]:
    """Per-method summary, 95% bootstrap intervals over scenarios and the answers' calibration, in the order
    of ``methods``; ``tau_direct`` (method -> threshold) is carried to the calibration table."""
    out = []
    for name in methods:
        eps = run.by_method(name)
        results = [r for e in eps for r in e.question_results()]
        cis = {k: bootstrap_ci(results, k, n_resamples=n_resamples, seed=seed) for k, _ in _SHOWN}
        conf = {(e.scenario, q): c for e in eps for q, c in e.answer_confidences().items()}
        out.append(MethodScore(name, summarize(results), cis, tuple(results), sum(e.steps for e in eps),
                               sum(e.wall_s for e in eps), calibration(scored_answers(results, conf)),
                               (tau_direct or {}).get(name)))
    return out


_WIDE = 170  # the one-line cells "0.123 [0.12, 0.45]" need this many columns; below it the interval wraps


def _table(title: str, scores: list[MethodScore], names: tuple[str, ...], width: int) -> Table | None:
    rows = [s for n in names for s in scores if s.method == n]
    ablations = names in _ABLATION_TABLES
    if not rows:
        return None
    wide = width >= _WIDE
    t = (Table(title=title, title_justify="left") if wide else
         Table(title=title, title_justify="left", box=box.SIMPLE_HEAD, padding=(0, 0, 0, 0), show_edge=False))
    t.add_column("Method", no_wrap=wide, overflow="fold")  # narrow: a long name folds, no column head is cut
    for key, head in _SHOWN:
        t.add_column(head if wide else _SHORT.get(key, head), justify="right", no_wrap=True)
    for s in rows:
        if ablations and s.method != names[0] and identical_by_construction(s.method, names[0]):
            t.add_row(s.method, f"= {names[0]}", *("—" for _ in _SHOWN[1:]))
            continue
        d = s.summary.as_dict()
        cells = ((d[k], *s.intervals[k]) for k, _ in _SHOWN)
        t.add_row(s.method, *(f"{v:.3f} [{lo:.2f}, {hi:.2f}]" if wide else f"{v:.3f}\n{_short(lo)}-{_short(hi)}"
                              for v, lo, hi in cells))
    return t


def _short(x: float) -> str:
    """An interval bound in three characters: ".78", "1.0"."""
    return "1.0" if x >= 0.995 else f"{x:.2f}".removeprefix("0")


def chance_accuracy(dataset: Dataset) -> float:
    """Accuracy of a uniform guess among the real (non-padding) choices, averaged over questions."""
    qs = [q for sc in dataset.scenarios for q in sc.questions]
    return sum(1.0 / sum(c != DUMMY_CHOICE for c in q.choices) for q in qs) / max(len(qs), 1)


_FLOORS_TITLE = "Floors: no perception (blind also knows nothing of homes)"
_ABLATION_TABLES = (TABLE_II, TABLE_II_PAPER)
_DELTA = {"acc": "ΔAcc ↑", "nuwl_exact": "ΔNUWL-exact ↓", "nuwl": "ΔNUWL ↓", "ns": "ΔNS ↓"}
_DELTA_SHORT = {"nuwl_exact": "ΔNUWL-x ↓"}


def _paired_table(rows: list[PairedRow], width: int) -> Table | None:
    """Each ablation minus its full method, paired bootstrap 95% interval; * where it excludes 0."""
    if not rows:
        return None
    wide = width >= 120
    t = Table(title=f"  paired differences to {rows[0].base} (same scenario resamples; * = interval excludes 0)",
              title_justify="left", box=box.SIMPLE_HEAD, padding=(0, 1, 0, 0), show_edge=False)
    t.add_column("Method", no_wrap=True)
    for m in PAIRED_METRICS:
        t.add_column(_DELTA[m] if wide else _DELTA_SHORT.get(m, _DELTA[m]), justify="right", no_wrap=True)
    for r in rows:
        if r.identical:  # narrow: a note short enough not to widen its column past the numbers
            t.add_row(r.method, IDENTICAL_NOTE if wide else f"= {r.base} (w=0)", *("" for _ in PAIRED_METRICS[1:]))
            continue
        cells = []
        for m in PAIRED_METRICS:
            d, lo, hi = r.diffs[m]
            star = "*" if r.resolved(m) else " "
            cells.append(f"{d:+.3f}{star} [{lo:+.2f}, {hi:+.2f}]" if wide else f"{d:+.3f}{star}\n{lo:+.2f},{hi:+.2f}")
        t.add_row(r.method, *cells)
    return t


def _groups(scores: list[MethodScore]) -> list[tuple[str, tuple[str, ...]]]:
    rest = tuple(s.method for s in scores
                 if s.method not in (*TABLE_I, *TABLE_II, *TABLE_II_PAPER, *BOUNDS, *FLOORS))
    groups = [
        ("Table I: ConEQsA vs sequential baselines (95% bootstrap CI over scenarios)", TABLE_I),
        ("Table II: ablations of the priority score, tuned weights", TABLE_II),
        ("Table II (paper's weights 1, 1, 1, 3): ablations, and the authors' released code", TABLE_II_PAPER),
        ("Bounds (read ground truth; not methods)", BOUNDS),
        (_FLOORS_TITLE, FLOORS),
        ("Other methods", rest),
    ]
    return [(title, names) for title, names in groups if any(s.method in names for s in scores)]


def paired_groups(scores: list[MethodScore], paired_base: str | None = None) -> list[tuple[str, ...]]:
    """The method lists of ``paired.json``, each base first: Table II's two (tuned and paper's weights) by
    default; with ``paired_base``, that method against every other method of the run."""
    if paired_base is None:
        return list(_ABLATION_TABLES)
    return [(paired_base, *(s.method for s in scores if s.method != paired_base))]


def print_tables(scores: list[MethodScore], console: Console, *, title: str | None = None,
                 chance: float | None = None, paired_base: str | None = None) -> None:
    """Table I (ConEQsA vs sequential baselines), Table II (ablations), the oracle bound, then the floors (no
    perception) with the accuracy of chance when ``chance`` is given, each as wide as the console allows;
    with ``title``, every method in one table of that title (``run``). With ``paired_base``, last, every
    other method's paired difference to that one."""
    groups = [(title, tuple(s.method for s in scores))] if title is not None else _groups(scores)
    for head, names in groups:
        t = _table(head, scores, names, console.width)
        if t is not None:
            console.print(t)
            if title is None and names in _ABLATION_TABLES:
                p = _paired_table(paired_rows(scores, names), console.width)
                if p is not None:
                    console.print(p)
            if head == _FLOORS_TITLE and chance is not None:
                console.print(f"chance (a uniform guess among the real choices): Acc {chance:.3f}")
    if paired_base is not None:
        p = _paired_table(paired_rows(scores, paired_groups(scores, paired_base)[0]), console.width)
        if p is not None:
            console.print(p)


_CALIBRATION_TITLE = ("Calibration of the answers' confidence. ECE: 10 equal-width bins; Brier: on the chosen answer; "
                      "conf: mean confidence; dir: direct answers (settled from memory, no step of their own); "
                      "tau: tau_direct; ≥ tau: whether dir Acc reaches it")
#: (key, header) of the calibration table, in its column order; short, so that it fits 80 columns.
_CAL_COLUMNS = (("n", "n"), ("ece", "ECE ↓"), ("brier", "Brier ↓"), ("accuracy", "Acc"), ("confidence", "conf"),
                ("direct_n", "dir n"), ("direct_accuracy", "dir Acc"), ("tau_direct", "tau"))


def _cal_cells(s: MethodScore) -> list[str]:
    """A calibration row's cells; "—" where nothing was measured (no answer, no direct answer, no threshold)."""
    c = s.calibration
    values = {**(c.as_dict() if c is not None else {}), "tau_direct": s.tau_direct}
    cells = []
    for key, _ in _CAL_COLUMNS:
        v = values.get(key)
        cells.append("—" if v is None else str(v) if isinstance(v, int) else f"{v:.3f}")
    return cells


def _cal_verdict(s: MethodScore) -> str:
    """Whether the direct answers' accuracy reaches ``tau_direct`` (what the threshold promises)."""
    c = s.calibration
    if c is None or s.tau_direct is None or c.direct_accuracy is None:
        return ""
    return "yes" if c.direct_accuracy >= s.tau_direct else "no"


def calibration_table(scores: list[MethodScore]) -> Table:
    """Per method: ECE, Brier score, accuracy and mean confidence of its answers, and the accuracy of its
    direct answers against its ``tau_direct`` (``coneqsa bench --calibration``)."""
    t = Table(title=_CALIBRATION_TITLE, title_justify="left", box=box.SIMPLE_HEAD, padding=(0, 1, 0, 0),
              show_edge=False)
    t.add_column("Method", overflow="fold")
    for _, head in _CAL_COLUMNS:
        t.add_column(head, justify="right", no_wrap=True)
    t.add_column("≥ tau", justify="right", no_wrap=True)
    for s in scores:
        t.add_row(s.method, *_cal_cells(s), _cal_verdict(s))
    return t


def format_calibration(scores: list[MethodScore]) -> str:
    """The calibration table as one markdown pipe table."""
    heads = [h for _, h in _CAL_COLUMNS]
    lines = ["| Method | " + " | ".join(heads) + " | dir Acc ≥ tau |", "| --- |" + " ---: |" * (len(heads) + 1)]
    lines += [f"| {s.method} | " + " | ".join(_cal_cells(s)) + f" | {_cal_verdict(s) or '—'} |" for s in scores]
    return "\n".join(lines) + "\n"


#: Output formats of the score tables: rich tables for people, the others for scripts.
FORMATS: tuple[str, ...] = ("table", "markdown", "csv", "json")


def format_scores(scores: list[MethodScore], fmt: str, *, calibration: bool = False) -> str:
    """The scores as ``markdown`` (one pipe table), ``csv`` (value, lo, hi per metric) or ``json`` text. With
    ``calibration``, markdown adds the calibration table after a blank line, csv the columns ``ece``, ``brier``,
    ``direct_n``, ``direct_accuracy`` and ``tau_direct`` at the end of each row, json a ``calibration``
    object per method (summary.json's); without it the text is the same as before calibration was measured."""
    keys = [k for k, _ in _SHOWN]
    if fmt == "json":
        data = {s.method: {**s.summary.as_dict(), "ci95": {k: list(v) for k, v in sorted(s.intervals.items())},
                           **(_calibration_block(s) if calibration else {})}
                for s in scores}
        return json.dumps(data, indent=2) + "\n"
    if fmt == "csv":
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["method", *(f"{k}{x}" for k in keys for x in ("", "_lo", "_hi")), "n_questions",
                    *(_CSV_CAL if calibration else ())])
        for s in scores:
            d = s.summary.as_dict()
            w.writerow([s.method, *(f"{v:.6f}" for k in keys for v in (d[k], *s.intervals[k])), d["n_questions"],
                        *(_csv_cal(s) if calibration else ())])
        return buf.getvalue()
    if fmt == "markdown":
        lines = ["| Method | " + " | ".join(h for _, h in _SHOWN) + " |", "| --- |" + " ---: |" * len(keys)]
        for s in scores:
            d = s.summary.as_dict()
            lines.append(f"| {s.method} | " + " | ".join(
                f"{d[k]:.3f} [{s.intervals[k][0]:.2f}, {s.intervals[k][1]:.2f}]" for k in keys) + " |")
        text = "\n".join(lines) + "\n"
        return text + "\n" + format_calibration(scores) if calibration else text
    raise ValueError(f"unknown format {fmt!r}; known: {', '.join(FORMATS)}")


_CSV_CAL = ("ece", "brier", "direct_n", "direct_accuracy", "tau_direct")


def _csv_cal(s: MethodScore) -> list[str]:
    """The calibration columns of a csv row; empty where nothing was measured."""
    values = {**(s.calibration.as_dict() if s.calibration is not None else {}), "tau_direct": s.tau_direct}
    return ["" if values.get(k) is None else str(values[k]) if isinstance(values[k], int) else f"{values[k]:.6f}"
            for k in _CSV_CAL]


def _calibration_block(score: MethodScore) -> dict[str, dict]:
    """``{"calibration": ...}`` of summary.json (with the method's ``tau_direct``); nothing when unmeasured."""
    if score.calibration is None:
        return {}
    block = score.calibration.as_dict()
    bins = block.pop("bins")
    return {"calibration": {**block, "tau_direct": score.tau_direct, "bins": bins}}


def write_outputs(run: BenchRun, scores: list[MethodScore], out_dir: Path, dataset: Dataset | None = None,
                  *, logs: bool = True, reference: dict[str, dict] | None = None,
                  paired_base: str | None = None) -> None:
    """``summary.json`` (deterministic bytes), ``intervals.json``, ``paired.json`` (``paired_groups``: Table II's,
    or every method against ``paired_base``), ``questions.csv``, every episode log (unless ``logs`` is False:
    a streamed run wrote them as they finished), and ``dataset.json`` (scenes inline) so that figures can draw
    each episode's floor plan. Each file is written whole or not at all. ``reference`` (method -> the
    authors' metrics) is written as each method's ``reference`` object."""
    with writing(out_dir):
        out_dir.mkdir(parents=True, exist_ok=True)
    if dataset is not None:
        atomic_write_text(out_dir / "dataset.json", dump_dataset(dataset))
    summary: dict[str, dict] = {s.method: {**s.summary.as_dict(), "calls_per_step": run.calls_per_step(s.method),
                                           **({"reference": reference[s.method]} if reference else {}),
                                           **_calibration_block(s)}
                                for s in scores}
    for name, costs in model_call_summary(run, [s.method for s in scores]).items():
        summary[name]["model_calls"] = costs
    atomic_write_text(out_dir / "summary.json", json.dumps(summary, indent=2) + "\n")
    intervals = {s.method: {k: list(v) for k, v in sorted(s.intervals.items())} for s in scores}
    atomic_write_text(out_dir / "intervals.json", json.dumps(intervals, indent=2) + "\n")
    paired = {names[0]: paired_json(paired_rows(scores, names)) for names in paired_groups(scores, paired_base)}
    atomic_write_text(out_dir / "paired.json", json.dumps(paired, indent=2) + "\n")
    buf = io.StringIO(newline="")
    w = csv.DictWriter(buf, fieldnames=["method", *ROW_FIELDS])
    w.writeheader()
    for s in scores:
        for r in s.results:
            w.writerow({"method": s.method, **r.as_row()})
    atomic_write_text(out_dir / "questions.csv", buf.getvalue())
    if logs:
        for ep in run.episodes:
            atomic_write_text(out_dir / "logs" / ep.method / f"{ep.scenario}.jsonl", log_text(ep))
