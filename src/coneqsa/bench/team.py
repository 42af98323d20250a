"""The team table: each method at several team sizes, with paired differences against one robot.

Computed from the episode logs alone: the metrics of ``coneqsa.metrics`` (Acc, DAR, NS, the three NUWL
readings), the steps of each robot (NS per robot: its steps per question over the budget, so that they
add up to NS), the questions each robot served most and how many of them it answered right, and the
makespan (the last answer's time). Every difference to N = 1 is paired: the same scenario resamples
for both sizes (95 %, 1,000 resamples, seed 0), each metric the ratio of its sums over the drawn
scenarios as the bench's intervals are.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from rich import box
from rich.table import Table

from coneqsa.bench.runner import BenchRun, Episode
from coneqsa.errors import Problem, ValidationError

__all__ = ["TEAM_METRICS", "TeamRow", "parse_agents", "team_json", "team_rows", "team_table"]

#: The metrics of the team table, in order (``makespan_s``: seconds, per scenario).
TEAM_METRICS: tuple[str, ...] = ("acc", "dar", "ns", "nuwl_exact", "nuwl", "nuwl_printed", "makespan_s")
_HEAD = {"acc": "Acc ↑", "dar": "DAR ↑", "ns": "NS ↓", "nuwl_exact": "NUWL-exact ↓", "nuwl": "NUWL ↓",
         "nuwl_printed": "NUWL-printed ↓", "makespan_s": "makespan s ↓"}


def parse_agents(text: str, option: str = "--agents", *, many: bool = True) -> tuple[int, ...]:
    """Team sizes from ``"2"`` or ``"1,2,3"``: each 1 to ``MAX_ROBOTS``, no repeats; else an error naming the
    option and the limit."""
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.dataset.schema import MAX_ROBOTS

    parts = [p.strip() for p in text.split(",")]
    sizes = []
    for p in parts:
        try:
            n = int(p)
        except ValueError:
            raise ArgumentError(f"{option} {text}: {p!r} is not a number of robots (1 to {MAX_ROBOTS})") from None
        if not 1 <= n <= MAX_ROBOTS:
            raise ArgumentError(f"{option} {text}: a team has 1 to {MAX_ROBOTS} robots, got {n}")
        sizes.append(n)
    if len(set(sizes)) != len(sizes):
        raise ArgumentError(f"{option} {text}: a team size is given twice")
    if not many and len(sizes) != 1:
        raise ArgumentError(f"{option} {text}: one team size here (`coneqsa bench` runs several)")
    return tuple(sizes)


@dataclass(frozen=True, slots=True)
class _Scenario:
    """One scenario's sums: per metric the sum over its questions (makespan: its value), and the counts."""

    name: str
    n: int
    sums: dict[str, float]
    robot_steps: tuple[float, ...]  # per robot, the sum over questions of its steps / budget
    served: tuple[tuple[int, int], ...]  # per robot, (questions it served most, of them answered right)


@dataclass(frozen=True)
class TeamRow:
    """One method at one team size: its values, NS per robot, what each robot served, and the paired
    difference to the same method with one robot (None for N = 1 itself)."""

    method: str
    robots: int
    values: dict[str, float]
    ns_per_robot: tuple[float, ...]
    served: tuple[tuple[int, int], ...]
    diff: dict[str, tuple[float, float, float]] | None


def _scenario(ep: Episode) -> _Scenario:
    results = ep.question_results()
    steps: dict[tuple[str, int], int] = {}
    robots = 1
    for e in ep.events:
        if e.type == "step_taken":
            r = e.robot  # type: ignore[attr-defined]
            steps[(e.qid, r)] = steps.get((e.qid, r), 0) + 1  # type: ignore[attr-defined]
            robots = max(robots, r + 1)
        elif e.type == "team_started":
            robots = max(robots, len(e.robots))  # type: ignore[attr-defined]
    sums = {k: math.fsum(_value(r, k) for r in results) for k in TEAM_METRICS if k != "makespan_s"}
    sums["makespan_s"] = max((r.t_answer for r in results), default=0.0)
    per_robot = tuple(math.fsum(steps.get((r.qid, i), 0) / r.max_steps for r in results) for i in range(robots))
    served = [[0, 0] for _ in range(robots)]
    for r in results:
        mine = [steps.get((r.qid, i), 0) for i in range(robots)]
        if max(mine) > 0:
            lead = mine.index(max(mine))
            served[lead][0] += 1
            served[lead][1] += int(r.correct)
    return _Scenario(ep.scenario, len(results), sums, per_robot, tuple((a, b) for a, b in served))


def _value(r, metric: str) -> float:
    return {"acc": float(r.correct), "dar": float(r.direct), "ns": r.ns, "nuwl_exact": r.nuwl_exact_term,
            "nuwl": r.nuwl_term, "nuwl_printed": r.nuwl_printed_term}[metric]


def _mean(scs: Sequence[_Scenario], metric: str) -> float:
    if metric == "makespan_s":
        return math.fsum(s.sums[metric] for s in scs) / len(scs)
    return math.fsum(s.sums[metric] for s in scs) / sum(s.n for s in scs)


def _paired(a: Sequence[_Scenario], b: Sequence[_Scenario], metric: str, *, n_resamples: int = 1000,
            seed: int = 0) -> tuple[float, float, float]:
    """``metric(a) - metric(b)`` with its paired percentile interval (the same scenario draws for both)."""
    sa = np.array([s.sums[metric] for s in a])
    sb = np.array([s.sums[metric] for s in b])
    per_scenario = metric == "makespan_s"
    ca = np.ones(len(a)) if per_scenario else np.array([s.n for s in a], dtype=np.float64)
    cb = np.ones(len(b)) if per_scenario else np.array([s.n for s in b], dtype=np.float64)
    point = float(sa.sum() / ca.sum() - sb.sum() / cb.sum())
    draws = np.random.default_rng(seed).integers(0, len(a), size=(n_resamples, len(a)))
    stats = sa[draws].sum(axis=1) / ca[draws].sum(axis=1) - sb[draws].sum(axis=1) / cb[draws].sum(axis=1)
    low, high = np.quantile(stats, [0.025, 0.975])
    return point, float(low), float(high)


def team_rows(runs: Mapping[int, BenchRun], methods: Sequence[str]) -> list[TeamRow]:
    """Every method at every team size of ``runs`` (size -> the bench of that size), method by method, the
    smallest size first; the differences are to N = 1 when ``runs`` has it."""
    out = []
    sizes = sorted(runs)
    for m in methods:
        per = {n: sorted((_scenario(e) for e in runs[n].by_method(m) if e.failure is None), key=lambda s: s.name)
               for n in sizes}
        base = per.get(1)
        for n in sizes:
            scs = per[n]
            if not scs:
                continue
            if base is not None and [s.name for s in scs] != [s.name for s in base]:
                raise ValidationError("cannot pair team sizes", [Problem(
                    f"method {m}", "scenarios", f"N = {n} and N = 1 ran on different scenarios")])
            total = sum(s.n for s in scs)
            robots = max(len(s.robot_steps) for s in scs)
            ns_r = tuple(math.fsum(s.robot_steps[i] for s in scs if i < len(s.robot_steps)) / total
                         for i in range(robots))
            served = tuple((sum(s.served[i][0] for s in scs if i < len(s.served)),
                            sum(s.served[i][1] for s in scs if i < len(s.served))) for i in range(robots))
            diff = None if n == 1 or base is None else {k: _paired(scs, base, k) for k in TEAM_METRICS}
            out.append(TeamRow(m, n, {k: _mean(scs, k) for k in TEAM_METRICS}, ns_r, served, diff))
    return out


def _fmt(metric: str) -> str:
    return ".0f" if metric == "makespan_s" else ".3f"


def _diff(row: TeamRow, metric: str) -> str:
    if row.diff is None:
        return "(base)"
    d, lo, hi = row.diff[metric]
    f = _fmt(metric)
    mark = " *" if lo > 0 or hi < 0 else ""
    return f"{d:+{f}} [{lo:+{f}}, {hi:+{f}}]{mark}"


def team_table(rows: Sequence[TeamRow], title: str = "Team") -> tuple[Table, Table]:
    """The team tables: the values of each method at each size (with NS per robot, and per robot the
    questions it served most and its accuracy on them), and each size's paired difference to N = 1 with
    the 95 % interval (``*``: the interval excludes 0)."""
    values = Table(title=f"{title}: values", box=box.SIMPLE_HEAD, caption="NS per robot adds up to NS; served: the "
                   "questions a robot took most steps for (its accuracy on them)")
    diffs = Table(title=f"{title}: difference to one robot (paired over scenarios, 95 % interval; * excludes 0)",
                  box=box.SIMPLE_HEAD)
    for t in (values, diffs):
        t.add_column("method", overflow="fold")
        t.add_column("N", justify="right")
        for k in TEAM_METRICS:
            t.add_column(_HEAD[k], justify="right", overflow="fold")
    values.add_column("NS per robot", justify="right", overflow="fold")
    values.add_column("served (acc)", justify="right", overflow="fold")
    for r in rows:
        per = " ".join(f"{v:.3f}" for v in r.ns_per_robot)
        served = " ".join(f"{n} ({c / n:.2f})" if n else "0" for n, c in r.served)
        values.add_row(r.method, str(r.robots), *(f"{r.values[k]:{_fmt(k)}}" for k in TEAM_METRICS), per, served)
        if r.diff is not None:
            diffs.add_row(r.method, str(r.robots), *(_diff(r, k) for k in TEAM_METRICS))
    return values, diffs


def team_json(rows: Sequence[TeamRow]) -> str:
    """The team table as JSON (``team.json``): per method and size, the values, NS per robot, what each robot
    served, and the paired differences to N = 1 as ``[difference, low, high]``."""
    body: dict[str, dict[str, object]] = {}
    for r in rows:
        body.setdefault(r.method, {})[str(r.robots)] = {
            "values": r.values, "ns_per_robot": list(r.ns_per_robot),
            "served": [{"questions": n, "correct": c} for n, c in r.served],
            "vs_one_robot": None if r.diff is None else {k: list(v) for k, v in r.diff.items()}}
    return json.dumps(body, indent=1) + "\n"
