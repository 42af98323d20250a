"""``coneqsa compare A B`` and ``bench --paired-base``: the intervals are the bench's paired.json for the same
inputs, other datasets or seeds are refused, verdicts follow each metric's direction, seeds parse strictly."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from coneqsa.bench.compare import (
    COMPARED_METRICS,
    HIGHER_IS_BETTER,
    ComparisonError,
    Side,
    check_comparable,
    compare,
    parse_seeds,
)
from coneqsa.bench.outdir import read_run_folder
from coneqsa.bench.paired import PAIRED_METRICS, paired_rows
from coneqsa.metrics import QuestionResult

METHODS = "explore-eqa,coneqsa,wo-priority"


def coneqsa(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", *args], capture_output=True, text=True,
                          timeout=600, env={**os.environ, "COLUMNS": "100"})


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("data") / "two.json"
    r = coneqsa("generate", "--scenes", "2", "--seed", "0", "--out", str(path))
    assert r.returncode == 0, r.stderr
    return path


@pytest.fixture(scope="module")
def bench_dir(data, tmp_path_factory) -> Path:
    """A bench of three methods whose paired.json is based on explore-eqa (``--paired-base``)."""
    out = tmp_path_factory.mktemp("bench") / "b"
    r = coneqsa("bench", "--dataset", str(data), "--methods", METHODS, "--out", str(out), "--workers", "2",
                "--paired-base", "explore-eqa")
    assert r.returncode == 0, r.stderr
    return out


def _diffs(payload: dict) -> dict[str, list[float]]:
    return {m: [payload["metrics"][m][k] for k in ("diff", "lo", "hi")] for m in PAIRED_METRICS}


@pytest.mark.slow
def test_paired_base_puts_every_other_method_against_it(bench_dir):
    paired = json.loads((bench_dir / "paired.json").read_text())
    assert list(paired) == ["explore-eqa"]
    assert list(paired["explore-eqa"]) == ["coneqsa", "wo-priority"]
    assert all(row["base"] == "explore-eqa" for row in paired["explore-eqa"].values())


@pytest.mark.slow
def test_paired_base_must_be_one_of_the_run(data, tmp_path):
    r = coneqsa("bench", "--dataset", str(data), "--methods", "coneqsa", "--out", str(tmp_path / "b"),
                "--paired-base", "explore-eqa")
    assert r.returncode == 1 and not (tmp_path / "b").exists()
    assert r.stderr.count("\n") == 1 and "--paired-base 'explore-eqa'" in r.stderr


@pytest.mark.slow
def test_compare_run_now_gives_the_intervals_of_paired_json(bench_dir, data, tmp_path):
    """The same dataset, seed, resample count and bootstrap seed: the same numbers, to the last bit."""
    r = coneqsa("compare", "explore-eqa", "wo-priority", "--dataset", str(data), "--json", str(tmp_path / "c.json"))
    assert r.returncode == 0, r.stderr
    got = json.loads((tmp_path / "c.json").read_text())
    row = json.loads((bench_dir / "paired.json").read_text())["explore-eqa"]["wo-priority"]
    assert _diffs(got) == {m: row[m] for m in PAIRED_METRICS}
    assert got["difference"] == "B minus A" and got["episodes_per_side"] == 2 and got["seeds"] == [0]
    assert set(got["metrics"]) == set(COMPARED_METRICS)
    assert got["dataset_digest"] == json.loads((bench_dir / "manifest.json").read_text())["dataset"]["digest"]
    assert "NUWL-exact" in r.stdout and "DAR@arrival" in r.stdout


@pytest.mark.slow
def test_folder_sides_equal_the_bench_tables_paired_rows(bench_dir):
    """Results read back from questions.csv are the run's own (floats round-trip), so a folder comparison
    is Table II's paired row (``paired_rows``, which the bench prints and writes) for that pair."""
    run = read_run_folder(bench_dir)
    assert run.methods == tuple(METHODS.split(",")) and run.seed == 0
    scores = [SimpleNamespace(method=m, results=run.results[m]) for m in run.methods]
    [row] = paired_rows(scores, ["coneqsa", "wo-priority"])
    side = {m: Side(f"b:{m}", m, "folder", run.dataset_digest, (0,), run.results[m]) for m in run.methods}
    c = compare(side["coneqsa"], side["wo-priority"])
    assert {d.metric: (d.diff, d.lo, d.hi) for d in c.diffs if d.metric in PAIRED_METRICS} == row.diffs


@pytest.mark.slow
def test_another_dataset_is_refused_naming_both(bench_dir, tmp_path):
    other = tmp_path / "other"
    shutil.copytree(bench_dir, other)
    manifest = json.loads((other / "manifest.json").read_text())
    manifest["dataset"]["digest"] = "0123456789abcdef"
    (other / "manifest.json").write_text(json.dumps(manifest))
    r = coneqsa("compare", f"{bench_dir}:coneqsa", f"{other}:wo-priority")
    assert r.returncode == 1 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "not run on the same dataset" in r.stderr
    assert str(bench_dir) in r.stderr and str(other) in r.stderr and "0123456789abcdef" in r.stderr


@pytest.mark.slow
def test_a_method_run_now_on_another_dataset_is_refused_before_it_runs(bench_dir, tmp_path):
    path = tmp_path / "one.json"
    assert coneqsa("generate", "--scenes", "1", "--seed", "3", "--out", str(path)).returncode == 0
    r = coneqsa("compare", f"{bench_dir}:coneqsa", "wo-priority", "--dataset", str(path))
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "not run on the same dataset" in r.stderr


@pytest.mark.slow
def test_other_seeds_are_refused(bench_dir, tmp_path):
    r = coneqsa("compare", f"{bench_dir}:coneqsa", f"{bench_dir}:wo-priority", "--seeds", "0-1")
    assert r.returncode == 1 and "--seeds 0-1" in r.stderr and "seed 0 only" in r.stderr
    other = tmp_path / "seed1"
    shutil.copytree(bench_dir, other)
    manifest = json.loads((other / "manifest.json").read_text())
    (other / "manifest.json").write_text(json.dumps({**manifest, "seed": 1}))
    r = coneqsa("compare", f"{bench_dir}:coneqsa", f"{other}:coneqsa")
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "not run with the same seeds" in r.stderr
    assert f"{bench_dir}:coneqsa (seeds 0)" in r.stderr and f"{other}:coneqsa (seeds 1)" in r.stderr
    a = Side("a", "m", "x", "d", (0, 1), ())
    with pytest.raises(ComparisonError, match="same seeds"):
        check_comparable(a, Side("b", "m", "x", "d", (0, 2), ()))
    check_comparable(a, Side("b", "m", "x", "d", (1, 0), ()))  # the order of the seeds does not matter


@pytest.mark.slow
def test_several_seeds_pair_scenarios_with_their_seeds_together(data, tmp_path):
    r = coneqsa("compare", "coneqsa", "wo-priority", "--dataset", str(data), "--seeds", "0-1", "--workers", "2",
                "--json", str(tmp_path / "s.json"))
    assert r.returncode == 0, r.stderr
    got = json.loads((tmp_path / "s.json").read_text())
    n_questions = sum(len(sc["questions"]) for sc in json.loads(data.read_text())["scenarios"])
    assert got["seeds"] == [0, 1] and got["scenarios"] == 2 and got["episodes_per_side"] == 4
    assert got["questions_per_side"] == 2 * n_questions


@pytest.mark.slow
def test_a_folder_holding_several_methods_needs_one_named(bench_dir):
    r = coneqsa("compare", str(bench_dir), "coneqsa")
    assert r.returncode == 1 and f"{bench_dir}:METHOD" in r.stderr and "explore-eqa" in r.stderr
    r = coneqsa("compare", f"{bench_dir}:nope", "coneqsa")
    assert r.returncode == 1 and "no method 'nope'" in r.stderr


# ------------------------------------------------------------------------------------------ pure
def _result(scenario: str, i: int, *, correct: bool, exact: float, ns: float) -> QuestionResult:
    return QuestionResult(scenario, f"{scenario}-q{i}", "location", 0.5, "A", "A" if correct else "B", correct,
                          1, 10, ns, False, False, 0.0, 0.0, 10.0, exact, exact, exact)


def _side(label: str, *, good: bool, seeds: tuple[int, ...] = (0,)) -> Side:
    """Ten scenarios; the good side is right on every question, waits less and explores less."""
    rs = [_result(f"s{k}", i, correct=good or i % 2 == 0, exact=k / 10 + (0.0 if good else 0.1),
                  ns=0.2 if good else 0.4) for k in range(10) for i in range(4)]
    return Side(label, label, "constructed", "d", seeds, tuple(rs))


def test_the_verdict_follows_each_metrics_direction():
    good, bad = _side("good", good=True), _side("bad", good=False)
    c = compare(bad, good, n_resamples=200)
    by = {d.metric: d for d in c.diffs}
    # B (good) has the higher Acc and the lower NS and NUWL: better on all three, whatever the sign of B - A
    assert by["acc"].diff > 0 and by["ns"].diff < 0 and by["nuwl_exact"].diff < 0
    for m in ("acc", "ns", "nuwl_exact", "nuwl", "nuwl_printed"):
        assert by[m].winner == "B", m
        assert by[m].verdict("bad", "good") == "B (good) better: interval excludes 0"
    assert by["dar"].short_verdict == "no difference"
    swapped = {d.metric: d.winner for d in compare(good, bad, n_resamples=200).diffs}
    assert swapped["acc"] == swapped["ns"] == swapped["nuwl_exact"] == "A"
    assert "acc" in HIGHER_IS_BETTER and "ns" not in HIGHER_IS_BETTER
    [exact, acc] = c.tallies
    assert (len(exact.b_better), len(exact.a_better), exact.ties) == (10, 0, 0)
    assert len(acc.b_better) == 10


def test_an_interval_across_zero_is_no_clear_difference():
    a = _side("a", good=False)
    rs = list(a.results)
    rs[0] = _result("s0", 0, correct=False, exact=rs[0].nuwl_exact_term, ns=rs[0].ns)  # one answer worse in s0
    rs[5] = _result("s1", 1, correct=True, exact=rs[5].nuwl_exact_term, ns=rs[5].ns)  # one better in another
    c = compare(a, Side("b", "b", "constructed", "d", (0,), tuple(rs)), n_resamples=500)
    acc = next(d for d in c.diffs if d.metric == "acc")
    assert acc.lo < 0 < acc.hi and acc.winner is None and acc.short_verdict == "no clear difference"


@pytest.mark.parametrize(("text", "seeds"), [("0-4", (0, 1, 2, 3, 4)), ("0,2,5", (0, 2, 5)), ("3", (3,)),
                                             (" 0 - 2 , 7", (0, 1, 2, 7)), ("5,1", (5, 1))])
def test_seeds_parse(text, seeds):
    assert parse_seeds(text) == seeds


@pytest.mark.parametrize(("text", "why"), [("", "is not a seed"), ("a", "is not a seed"), ("-1", "is not a seed"),
                                           ("1-", "is not a seed"), ("0,,2", "is not a seed"),
                                           ("3-1", "runs backwards"), ("0,0", "seed 0 is named twice"),
                                           ("0-2,1", "seed 1 is named twice"), ("0-5000", "more than")])
def test_bad_seeds_are_one_line_naming_the_option(text, why):
    with pytest.raises(ComparisonError, match=why) as exc:
        parse_seeds(text)
    assert str(exc.value).startswith(f"--seeds {text!r}:") and "\n" not in str(exc.value)


def test_a_bare_method_name_is_the_method_even_beside_a_folder_of_that_name(tmp_path, monkeypatch):
    from coneqsa.cli.compare import _side_arg

    (tmp_path / "coneqsa").mkdir()
    monkeypatch.chdir(tmp_path)
    assert _side_arg("coneqsa", "A").folder is None
    assert _side_arg("./coneqsa", "A").folder == Path("./coneqsa")
