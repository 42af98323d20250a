"""Two methods on the same dataset and seeds: per-metric paired differences (B minus A) with paired-bootstrap
95% intervals, a verdict per metric that respects its direction, and per-scenario wins and losses.

The bootstrap is ``coneqsa.metrics.paired_bootstrap_diff``, the one behind ``paired.json``: it resamples
scenarios, the same ones for both sides. With several seeds a scenario's questions of every seed stay
together in one resampled unit (seeds are repeated measurements of one house, not independent houses), so
with one seed the intervals are exactly the bench's. Pure: from per-question results to the comparison.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from rich import box
from rich.table import Table

from coneqsa.errors import ConEQsAError
from coneqsa.metrics import QuestionResult, paired_bootstrap_diff, scenario_metrics, summarize

__all__ = ["COMPARED_METRICS", "HIGHER_IS_BETTER", "MAX_SEEDS", "TALLIED_METRICS", "Comparison", "ComparisonError",
           "MetricDiff", "Side", "Tally", "check_comparable", "compare", "comparison_json", "comparison_tables",
           "parse_seeds"]

#: Every metric compared, the headline NUWL reading first among the three.
COMPARED_METRICS: tuple[str, ...] = ("acc", "dar", "dar_on_arrival", "ns", "nuwl_exact", "nuwl", "nuwl_printed")
#: Metrics where a larger value is better; for the others (NS and the NUWL readings) smaller is better.
HIGHER_IS_BETTER: frozenset[str] = frozenset({"acc", "dar", "dar_on_arrival"})
#: The metrics whose per-scenario wins and losses are shown.
TALLIED_METRICS: tuple[str, ...] = ("nuwl_exact", "acc")
_HEADS = {"acc": "Acc ↑", "dar": "DAR ↑", "dar_on_arrival": "DAR@arrival ↑", "ns": "NS ↓",
          "nuwl_exact": "NUWL-exact ↓", "nuwl": "NUWL ↓", "nuwl_printed": "NUWL-printed ↓"}
_SEED_PART = re.compile(r"\s*([0-9]+)\s*(?:-\s*([0-9]+)\s*)?")
#: The most seeds ``parse_seeds`` accepts (each is a full run of both methods).
MAX_SEEDS = 1000
_TIE = 1e-12  # per-scenario means closer than this are a tie (fsum of the same values is exact anyway)


class ComparisonError(ConEQsAError):
    """Two sides that cannot be compared (other dataset or seeds), or a malformed ``--seeds``."""


@dataclass(frozen=True, slots=True)
class Side:
    """One side of a comparison: its label (the argument as given), the method, where its results come from
    (``run now`` or a folder), the dataset digest and seeds it ran on, and its per-question results."""

    label: str
    method: str
    source: str
    dataset_digest: str
    seeds: tuple[int, ...]
    results: tuple[QuestionResult, ...]
    config_digest: str | None = None


@dataclass(frozen=True, slots=True)
class MetricDiff:
    """``b - a`` of one metric with its paired-bootstrap interval ``[lo, hi]``."""

    metric: str
    a: float
    b: float
    diff: float
    lo: float
    hi: float

    @property
    def winner(self) -> str | None:
        """"A" or "B" when the interval excludes 0, in the metric's direction; None otherwise."""
        if not (self.lo > 0.0 or self.hi < 0.0):
            return None
        up = self.diff > 0.0
        return "B" if up == (self.metric in HIGHER_IS_BETTER) else "A"

    def verdict(self, a: str | None = None, b: str | None = None) -> str:
        """One line: which side is better and why, or that the benchmark does not tell them apart; with the
        labels ``a`` and ``b``, the better side is named."""
        if self.diff == self.lo == self.hi == 0.0:
            return "no difference (every resample equal)"
        w = self.winner
        if w is None:
            return "no clear difference: interval includes 0"
        label = a if w == "A" else b
        return f"{w}{f' ({label})' if label else ''} better: interval excludes 0"

    @property
    def short_verdict(self) -> str:
        """The verdict in a table cell: "B better", "A better", "no clear difference" or "no difference"."""
        if self.diff == self.lo == self.hi == 0.0:
            return "no difference"
        return f"{self.winner} better" if self.winner else "no clear difference"


@dataclass(frozen=True, slots=True)
class Tally:
    """Per scenario (its seeds pooled), where B's metric is better, where A's, and how many are equal."""

    metric: str
    b_better: tuple[str, ...]
    a_better: tuple[str, ...]
    ties: int


@dataclass(frozen=True, slots=True)
class Comparison:
    """B minus A: a ``MetricDiff`` per metric of ``COMPARED_METRICS``, a ``Tally`` per ``TALLIED_METRICS``, and the
    bootstrap that made the intervals."""

    a: Side
    b: Side
    diffs: tuple[MetricDiff, ...]
    tallies: tuple[Tally, ...]
    n_scenarios: int
    n_resamples: int
    bootstrap_seed: int
    level: float = 0.95

    @property
    def seeds(self) -> tuple[int, ...]:
        return self.a.seeds

    @property
    def n_episodes(self) -> int:
        """Episodes per side: scenarios x seeds."""
        return self.n_scenarios * len(self.seeds)

    @property
    def n_questions(self) -> int:
        """Questions per side, over every seed."""
        return len(self.a.results)


def parse_seeds(text: str, option: str = "--seeds") -> tuple[int, ...]:
    """Seeds from ``0-4``, ``0,2,5`` or a mix (``0-2,7``), in the order given; anything else (empty, negative,
    a range that runs backwards, a seed named twice, more than ``MAX_SEEDS``) is a one-line error naming
    ``option``."""
    seeds: list[int] = []
    for part in text.split(","):
        m = _SEED_PART.fullmatch(part)
        if m is None:
            raise ComparisonError(f"{option} {text!r}: {part.strip()!r} is not a seed (a whole number from 0) or a "
                                  "range N-M of seeds; e.g. 0-4 or 0,2,5")
        lo, hi = int(m[1]), int(m[2] if m[2] is not None else m[1])
        if hi < lo:
            raise ComparisonError(f"{option} {text!r}: range {part.strip()!r} runs backwards; write {hi}-{lo}")
        if len(seeds) + hi - lo + 1 > MAX_SEEDS:
            raise ComparisonError(f"{option} {text!r}: more than {MAX_SEEDS} seeds")
        for s in range(lo, hi + 1):
            if s in seeds:
                raise ComparisonError(f"{option} {text!r}: seed {s} is named twice")
            seeds.append(s)
    return tuple(seeds)


def check_comparable(a: Side, b: Side) -> None:
    """Refuse, in one line naming both sides, two sides not run on the same dataset or the same seeds."""
    if a.dataset_digest != b.dataset_digest:
        raise ComparisonError(f"A {a.label} (dataset {a.dataset_digest}) and B {b.label} (dataset {b.dataset_digest}) "
                              "were not run on the same dataset; compare runs of one dataset")
    if sorted(a.seeds) != sorted(b.seeds):
        raise ComparisonError(f"A {a.label} (seeds {_seeds(a.seeds)}) and B {b.label} (seeds {_seeds(b.seeds)}) "
                              "were not run with the same seeds; compare runs of the same seeds (--seeds)")


def compare(a: Side, b: Side, *, n_resamples: int = 1000, seed: int = 0, level: float = 0.95) -> Comparison:
    """B minus A on every metric of ``COMPARED_METRICS``, each interval from the same scenario resamples as
    ``paired.json``'s (``seed``, ``n_resamples``), and the per-scenario tallies of ``TALLIED_METRICS``."""
    check_comparable(a, b)
    sa, sb = summarize(a.results).as_dict(), summarize(b.results).as_dict()
    diffs = []
    for m in COMPARED_METRICS:
        d, lo, hi = paired_bootstrap_diff(b.results, a.results, m, n_resamples=n_resamples, seed=seed, level=level)
        diffs.append(MetricDiff(m, float(sa[m]), float(sb[m]), d, lo, hi))
    per_a = {s.scenario: s.summary.as_dict() for s in scenario_metrics(a.results)}
    per_b = {s.scenario: s.summary.as_dict() for s in scenario_metrics(b.results)}
    tallies = tuple(_tally(m, per_a, per_b) for m in TALLIED_METRICS)
    return Comparison(a, b, tuple(diffs), tallies, len(per_a), n_resamples, seed, level)


def _tally(metric: str, per_a: dict[str, dict[str, float | int]], per_b: dict[str, dict[str, float | int]]) -> Tally:
    sign = 1.0 if metric in HIGHER_IS_BETTER else -1.0
    b_better, a_better, ties = [], [], 0
    for sc, row in per_a.items():
        gain = sign * (float(per_b[sc][metric]) - float(row[metric]))
        if gain > _TIE:
            b_better.append(sc)
        elif gain < -_TIE:
            a_better.append(sc)
        else:
            ties += 1
    return Tally(metric, tuple(b_better), tuple(a_better), ties)


def _seeds(seeds: Sequence[int]) -> str:
    return ",".join(map(str, seeds)) or "none"


def _side_json(s: Side) -> dict[str, object]:
    return {"label": s.label, "method": s.method, "source": s.source, "config_digest": s.config_digest}


def comparison_json(c: Comparison) -> dict[str, object]:
    """The comparison as plain data for ``--json``: every number of the tables, and the scenarios of each tally."""
    return {
        "a": _side_json(c.a), "b": _side_json(c.b), "difference": "B minus A",
        "dataset_digest": c.a.dataset_digest, "seeds": list(c.seeds), "scenarios": c.n_scenarios,
        "episodes_per_side": c.n_episodes, "questions_per_side": c.n_questions,
        "bootstrap": {"resamples": c.n_resamples, "seed": c.bootstrap_seed, "level": c.level,
                      "unit": "scenario (its seeds together), the same resamples for A and B"},
        "metrics": {d.metric: {"better": "higher" if d.metric in HIGHER_IS_BETTER else "lower", "a": d.a, "b": d.b,
                               "diff": d.diff, "lo": d.lo, "hi": d.hi, "winner": d.winner,
                               "verdict": d.verdict(c.a.label, c.b.label)} for d in c.diffs},
        "per_scenario": {t.metric: {"b_better": list(t.b_better), "a_better": list(t.a_better), "ties": t.ties}
                         for t in c.tallies},
    }


def comparison_tables(c: Comparison) -> list[Table]:
    """The differences table (one row per metric, its verdict last) and the per-scenario wins and losses."""
    title = (f"B − A, B = {c.b.label} ({c.b.source}), A = {c.a.label} ({c.a.source}): paired bootstrap "
             f"{round(c.level * 100)}% interval over scenarios; better = the interval excludes 0 in the metric's "
             "direction (↑ higher is better, ↓ lower); NUWL-exact is the headline")
    t = Table(title=title, title_justify="left", box=box.SIMPLE_HEAD, show_edge=False, padding=(0, 1, 0, 0))
    for head in ("Metric", "A", "B", "B − A", "interval", "verdict"):
        t.add_column(head, justify="left" if head in ("Metric", "verdict") else "right", no_wrap=True)
    for d in c.diffs:
        t.add_row(_HEADS[d.metric], f"{d.a:.3f}", f"{d.b:.3f}", f"{d.diff:+.3f}", f"[{d.lo:+.3f}, {d.hi:+.3f}]",
                  d.short_verdict)
    w = Table(title=f"per scenario ({c.n_scenarios}, seeds pooled): where each side is better",
              title_justify="left", box=box.SIMPLE_HEAD, show_edge=False, padding=(0, 1, 0, 0))
    for head in ("Metric", "B better", "A better", "equal"):
        w.add_column(head, justify="left" if head == "Metric" else "right", no_wrap=True)
    for tally in c.tallies:
        w.add_row(_HEADS[tally.metric], str(len(tally.b_better)), str(len(tally.a_better)), str(tally.ties))
    return [t, w]
