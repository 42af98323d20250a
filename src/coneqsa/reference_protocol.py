"""The metrics as the authors' evaluator computes them (``evaluate_para_eqa.py``; reference notes, section 2).

Per group (scenario), from the answers in the order they were written (finish order):

- a question is direct when it took no step (the evaluator's ``max_steps == -1 and used_steps == 0``);
  ``ns = used_steps / max_steps``, 0 when direct;
- Acc and DAR are the group's shares; NS is the mean ``ns`` over the *explored* questions only (0 when
  every question was direct), not over all questions as the paper's formula has it;
- NUWL has two branches. Concurrent methods (the time branch, the paper's printed equation):
  ``W_i = ns_i + sum of ns_j over j != i with start_j < request_i``. The sequential baselines, which
  the authors run with all questions sent at t = 0 (the order branch): ``W_k = ns_1 + ... + ns_k`` in
  finish order. The group's NUWL is ``sum_i u_i W_i / N_group`` with the annotated urgency.

Across groups Acc, DAR and NS are macro averages (each group counts once); NUWL is micro
(``sum of u_i W_i`` over all questions, divided by the number of questions). This module reproduces
those numbers so that ours can be set beside the paper's; it is not our headline reading.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from coneqsa.errors import Problem, ValidationError
from coneqsa.metrics import QuestionResult

__all__ = [
    "REFERENCE_METRICS",
    "AnswerRecord",
    "ReferenceMetrics",
    "records_from_results",
    "reference_for",
    "reference_metrics",
    "reference_table",
    "uses_order_branch",
]

REFERENCE_METRICS: tuple[str, ...] = ("acc", "dar", "ns", "nuwl")


@dataclass(frozen=True, slots=True)
class AnswerRecord:
    """One entry of the authors' per-group answers file: ``max_steps`` is -1 for a direct answer."""

    group: str
    urgency: float
    correct: bool
    used_steps: int
    max_steps: int
    request: float
    start: float

    @property
    def direct(self) -> bool:
        return self.max_steps == -1 and self.used_steps == 0

    @property
    def ns(self) -> float:
        return 0.0 if self.direct else self.used_steps / self.max_steps


@dataclass(frozen=True, slots=True)
class ReferenceMetrics:
    """Acc, DAR, NS (macro over groups) and NUWL (micro over questions), the authors' way."""

    acc: float
    dar: float
    ns: float
    nuwl: float
    n_questions: int
    n_groups: int

    def as_dict(self) -> dict[str, float | int]:
        return {**{k: getattr(self, k) for k in REFERENCE_METRICS}, "n_questions": self.n_questions,
                "n_groups": self.n_groups}


def uses_order_branch(method: object) -> bool:
    """Whether the authors score this method with the order branch: their two sequential baselines,
    here the methods without a Finishing Module (``explore-eqa``, ``memory-eqa``). ``method`` is a
    resolved method (``coneqsa.methods.resolve``), whose ``finishing`` says whether it has one."""
    finishing = getattr(method, "finishing", None)
    if not isinstance(finishing, bool):
        raise TypeError(f"uses_order_branch needs a resolved method (coneqsa.methods.resolve), got {method!r:.80}")
    return not finishing


def records_from_results(results: Iterable[QuestionResult]) -> list[AnswerRecord]:
    """Our per-question results as the authors' answers files would hold them: grouped by scenario,
    each group in finish order (ties kept in arrival order)."""
    groups: dict[str, list[QuestionResult]] = {}
    for r in results:
        groups.setdefault(r.scenario, []).append(r)
    out: list[AnswerRecord] = []
    for name, group in groups.items():
        for r in sorted(group, key=lambda r: r.t_answer):
            out.append(AnswerRecord(group=name, urgency=r.urgency, correct=r.correct, used_steps=r.used_steps,
                                    max_steps=-1 if r.direct else r.max_steps, request=r.t_req, start=r.t_start))
    return out


def reference_metrics(records: Sequence[AnswerRecord], *, order_branch: bool) -> ReferenceMetrics:
    """The evaluator's overall numbers for one method; ``records`` are in finish order within each group."""
    if not records:
        raise ValidationError("nothing to evaluate", [Problem("reference_metrics", "records", "holds no answer")])
    bad = [Problem(f"group {r.group}", "max_steps", f"{r.max_steps} with {r.used_steps} steps used")
           for r in records if not r.direct and r.max_steps <= 0]
    if bad:
        raise ValidationError("an explored answer needs a positive step budget", bad)
    groups: dict[str, list[AnswerRecord]] = {}
    for r in records:
        groups.setdefault(r.group, []).append(r)
    accs, dars, nss, weighted = [], [], [], []
    for group in groups.values():
        n = len(group)
        accs.append(sum(r.correct for r in group) / n)
        dars.append(sum(r.direct for r in group) / n)
        explored = [r.ns for r in group if not r.direct]
        nss.append(math.fsum(explored) / len(explored) if explored else 0.0)
        weighted.extend(_order_terms(group) if order_branch else _time_terms(group))
    n_groups = len(groups)
    return ReferenceMetrics(acc=math.fsum(accs) / n_groups, dar=math.fsum(dars) / n_groups,
                            ns=math.fsum(nss) / n_groups, nuwl=math.fsum(weighted) / len(records),
                            n_questions=len(records), n_groups=n_groups)


def _time_terms(group: Sequence[AnswerRecord]) -> list[float]:
    """``u_i * (ns_i + sum of ns_j, j != i, started before i was requested)``."""
    return [r.urgency * (r.ns + math.fsum(o.ns for k, o in enumerate(group) if k != i and o.start < r.request))
            for i, r in enumerate(group)]


def _order_terms(group: Sequence[AnswerRecord]) -> list[float]:
    """``u_k * (ns_1 + ... + ns_k)`` in the order the answers were written."""
    terms, running = [], 0.0
    for r in group:
        running += r.ns
        terms.append(r.urgency * running)
    return terms


def reference_for(results: Iterable[QuestionResult], method: object) -> dict[str, float | int | str]:
    """The ``reference`` object of ``summary.json`` for one method: the four metrics, the NUWL branch
    used ("time" or "order"), and the counts."""
    order = uses_order_branch(method)
    m = reference_metrics(records_from_results(results), order_branch=order)
    return {**m.as_dict(), "nuwl_branch": "order" if order else "time"}


def reference_table(reference: dict[str, dict[str, float | int]]):
    """A rich table of the reference numbers per method (for the terminal)."""
    from rich.table import Table

    t = Table(title="The authors' evaluator (--protocol reference)", title_justify="left",
              caption="Acc, DAR, NS (explored questions only) macro over scenarios; NUWL micro, by the printed "
                      "time rule or, (*), the running sum in finish order", caption_justify="left")
    t.add_column("Method")
    for head in ("Acc ↑", "DAR ↑", "NS ↓", "NUWL ↓"):
        t.add_column(head, justify="right")
    for name, row in reference.items():
        mark = " (*)" if row.get("nuwl_branch") == "order" else ""
        t.add_row(f"{name}{mark}", *(f"{row[k]:.3f}" for k in REFERENCE_METRICS))
    return t
