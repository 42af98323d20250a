"""Table II's paired bootstrap, the paper-weights ablations and the ``coneqsa-reference`` method."""

from __future__ import annotations

from dataclasses import fields

import pytest

from coneqsa.bench.paired import IDENTICAL_NOTE, paired_rows
from coneqsa.errors import UnknownNameError, ValidationError
from coneqsa.methods import METHODS, TABLE_II, TABLE_II_PAPER, identical_by_construction, resolve
from coneqsa.metrics import QuestionResult, bootstrap_ci, paired_bootstrap_diff
from coneqsa.modules.priority import DEFAULT_WEIGHTS, PAPER_WEIGHTS, TERMS


def _result(scenario: str, i: int, *, correct: bool, exact: float) -> QuestionResult:
    return QuestionResult(scenario, f"{scenario}-q{i}", "location", 0.5, "A", "A" if correct else "B", correct,
                          1, 10, 0.1, False, False, 0.0, 0.0, 10.0, exact, exact, exact)


def _method(n_scenarios: int, *, shift: float, seed_spread: bool = True) -> list[QuestionResult]:
    """Scenario k has a large common NUWL-exact level k/n (shared by both methods) plus ``shift``."""
    out = []
    for k in range(n_scenarios):
        base = k / n_scenarios if seed_spread else 0.5
        out += [_result(f"s{k}", i, correct=(i + k) % 2 == 0, exact=base + shift) for i in range(5)]
    return out


def test_identical_methods_differ_by_exactly_zero() -> None:
    a = _method(12, shift=0.0)
    assert paired_bootstrap_diff(a, a, "acc") == (0.0, 0.0, 0.0)


def test_pairing_resolves_a_small_shift_the_unpaired_intervals_cannot() -> None:
    base, better = _method(20, shift=0.0), _method(20, shift=-0.05)
    d, _, hi = paired_bootstrap_diff(better, base, "nuwl_exact", n_resamples=500)
    assert d == pytest.approx(-0.05) and hi < 0.0
    # unpaired, the scenario spread (0 .. 0.95) swamps the difference: the two intervals overlap
    lo_a, hi_a = bootstrap_ci(better, "nuwl_exact", n_resamples=500)
    lo_b, hi_b = bootstrap_ci(base, "nuwl_exact", n_resamples=500)
    assert lo_b < hi_a and lo_a < hi_b


def test_paired_diff_is_antisymmetric_and_seeded() -> None:
    a, b = _method(10, shift=0.1), _method(10, shift=0.0)
    d1, lo1, hi1 = paired_bootstrap_diff(a, b, "nuwl_exact", seed=3)
    d2, lo2, hi2 = paired_bootstrap_diff(b, a, "nuwl_exact", seed=3)
    assert d1 == pytest.approx(-d2) and lo1 == pytest.approx(-hi2) and hi1 == pytest.approx(-lo2)
    assert paired_bootstrap_diff(a, b, "nuwl_exact", seed=3) == (d1, lo1, hi1)


def test_paired_diff_rejects_unpaired_input() -> None:
    with pytest.raises(ValidationError, match="same scenarios"):
        paired_bootstrap_diff(_method(3, shift=0), _method(4, shift=0), "acc")
    with pytest.raises(UnknownNameError):
        paired_bootstrap_diff(_method(3, shift=0), _method(3, shift=0), "speed")
    with pytest.raises(ValidationError, match="no question"):
        paired_bootstrap_diff([], [], "acc")


@pytest.mark.parametrize("term", TERMS)
def test_a_zero_weight_ablation_is_the_full_method_itself(term: str) -> None:
    weight = getattr(DEFAULT_WEIGHTS, f"w_{term[0]}")
    assert identical_by_construction(f"wo-{term}", "coneqsa") == (weight == 0.0)
    assert not identical_by_construction(f"wo-{term}-paper", "coneqsa-paper-weights")  # every paper weight > 0


def _weights(name: str):
    m = resolve(name)
    assert m.spec.pool.use == "priority"
    return m.params("pool")


def test_paper_table_uses_the_paper_weights_with_one_term_off() -> None:
    assert _weights("coneqsa-paper-weights") == PAPER_WEIGHTS == type(PAPER_WEIGHTS)(1, 1, 1, 3, 0)
    for term in TERMS:
        w = _weights(f"wo-{term}-paper")
        for f in fields(w):
            expected = 0.0 if f.name == f"w_{term[0]}" else getattr(PAPER_WEIGHTS, f.name)
            assert getattr(w, f.name) == expected
    assert set(TABLE_II) | set(TABLE_II_PAPER) <= set(METHODS)
    assert TABLE_II[0] == "coneqsa" and TABLE_II_PAPER[0] == "coneqsa-paper-weights"


def test_reference_method_is_the_authors_configuration() -> None:
    ref = resolve("coneqsa-reference")
    assert _weights("coneqsa-reference") == PAPER_WEIGHTS and ref.finishing
    assert not ref.host("planner").shared_memory and not ref.host("planner").preempt
    assert resolve("coneqsa").host("planner").preempt  # the switch is the method's, not global


class _Score:
    def __init__(self, name: str, results: list[QuestionResult]) -> None:
        self.method, self.results = name, results


def test_paired_rows_mark_identical_rows_and_compare_the_rest() -> None:
    base, worse = _method(8, shift=0.0), _method(8, shift=0.2)
    scores = [_Score("coneqsa", base), _Score("wo-urgency", worse), _Score("wo-scope", base),
              _Score("wo-priority", worse)]
    rows = {r.method: r for r in paired_rows(scores, TABLE_II, n_resamples=200)}
    assert set(rows) == {"wo-urgency", "wo-scope", "wo-priority"}  # unscored names are left out
    scope_identical = DEFAULT_WEIGHTS.w_s == 0.0
    assert rows["wo-scope"].identical == scope_identical and (rows["wo-scope"].diffs == {}) == scope_identical
    assert not rows["wo-priority"].identical
    d = rows["wo-priority"].diffs["nuwl_exact"][0]
    assert d == pytest.approx(0.2) and rows["wo-priority"].resolved("nuwl_exact")
    assert "identical by construction" in IDENTICAL_NOTE
    assert paired_rows(scores[1:], TABLE_II) == []  # no full method, nothing to compare with


def test_table_ii_prints_the_paired_differences_and_marks_identical_rows(tmp_path) -> None:
    import json

    from rich.console import Console

    from coneqsa.bench.tables import MethodScore, print_tables, write_outputs
    from coneqsa.metrics import summarize

    base, worse = _method(8, shift=0.0), _method(8, shift=0.2)

    def score(name: str, res: list[QuestionResult]) -> MethodScore:
        return MethodScore(name, summarize(res), {}, tuple(res), 0, 0.0)

    scores = [score("coneqsa", base), score("wo-urgency", worse), score("wo-scope", base)]
    scores = [MethodScore(s.method, s.summary, {k: (0.0, 1.0) for k in s.summary.as_dict()}, s.results, 0, 0.0)
              for s in scores]
    console = Console(width=200, record=True)
    print_tables(scores, console)
    text = console.export_text()
    assert "paired differences to coneqsa" in text and "ΔNUWL-exact" in text
    assert "+0.200*" in text  # wo-urgency's NUWL-exact shift, resolved
    assert (IDENTICAL_NOTE in text) == (DEFAULT_WEIGHTS.w_s == 0.0)

    narrow = Console(width=80, record=True)
    print_tables(scores, narrow)
    lines = narrow.export_text().splitlines()
    assert max(len(ln) for ln in lines) <= 80
    paired = lines[next(i for i, ln in enumerate(lines) if "paired differences" in ln):]
    assert any(ln.split()[:1] == ["wo-urgency"] and "+0.200*" in ln for ln in paired), paired  # no label cut
    assert any(ln.split()[:1] == ["wo-scope"] for ln in paired), paired

    from coneqsa.bench.runner import BenchRun

    write_outputs(BenchRun((), 0.0, 1), scores, tmp_path, logs=False)
    paired = json.loads((tmp_path / "paired.json").read_text())
    assert paired["coneqsa"]["wo-urgency"]["nuwl_exact"][0] == pytest.approx(0.2)
    assert paired["coneqsa-paper-weights"] == {}  # its full method was not run
