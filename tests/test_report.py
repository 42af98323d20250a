"""Episode figures, GIFs and the HTML report on a small real bench; readable errors on bad logs."""

from __future__ import annotations

import html
import io
import json
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest
from PIL import Image

from coneqsa.bench.figures import draw_timeline, episode_figure, find_scene, frame_steps
from coneqsa.errors import MessageError, ValidationError
from coneqsa.metrics import SUMMARY_METRICS
from coneqsa.protocol import (
    Answered,
    Enqueued,
    Preempted,
    QuestionArrived,
    ScenarioFinished,
    ScenarioStarted,
    Selected,
    StepTaken,
    write_log,
)
from coneqsa.timeline import pool_at, read_episode

METHODS = ["coneqsa", "explore-eqa"]
#: The small bench also runs an ablation that is coneqsa by construction (wo-scope: its tuned weight is 0), one
#: that is not, both Table II bases, a bound and a floor, so that the report has every table of the terminal.
BENCH_METHODS = [*METHODS, "wo-scope", "wo-urgency", "coneqsa-paper-weights", "wo-urgency-paper", "oracle", "blind"]
CHROMIUM = Path("/usr/bin/chromium")


def coneqsa(*args: str) -> subprocess.CompletedProcess[str]:
    # A wide console so that rich does not fold a long one-line error at 80 columns.
    env = {**os.environ, "COLUMNS": "1000"}
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True,
                          timeout=300, env=env)


@pytest.fixture(scope="module")
def small_bench():
    """The 2-scene bench: its dataset, run and scores (with each method's ``tau_direct``, as the command's)."""
    from coneqsa.bench.runner import run_episodes
    from coneqsa.bench.tables import direct_threshold, score_run
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.methods import resolve

    ds = generate_dataset("test", 2, 0)
    run = run_episodes(ds, BENCH_METHODS)
    scores = score_run(run, BENCH_METHODS, n_resamples=200,
                       tau_direct={m: direct_threshold(resolve(m)) for m in BENCH_METHODS})
    return ds, run, scores


@pytest.fixture(scope="module")
def bench_dir(small_bench, tmp_path_factory) -> Path:
    from coneqsa.bench.tables import write_outputs

    ds, run, scores = small_bench
    out = tmp_path_factory.mktemp("bench")
    write_outputs(run, scores, out, ds)
    return out


@pytest.fixture(scope="module")
def report_html(bench_dir, tmp_path_factory) -> Path:
    """The report of the small bench, written by the command as a user runs it."""
    out = tmp_path_factory.mktemp("report") / "report.html"
    r = coneqsa("-q", "report", str(bench_dir), "--out", str(out))
    assert r.returncode == 0, r.stderr
    return out


def _log(bench_dir: Path, method: str = "coneqsa") -> Path:
    return sorted((bench_dir / "logs" / method).glob("*.jsonl"))[0]


# ------------------------------------------------------------------------------------------ a hand-made episode
def _hand_log(path: Path) -> Path:
    """q1 and q2 arrive at 0; q1 explores 2 steps, q3 arrives and preempts it for 1 step, q1 resumes for
    1 step, then q2 is answered from memory without a step of its own."""
    def arrive(q: str, t: float, u: float) -> QuestionArrived:
        return QuestionArrived(t=t, qid=q, text=f"question {q}?", choices=("a", "b", "c", "d"), answer="A",
                               urgency=u, category="existence", max_steps=10)

    pose = (1.0, 1.0, 0.0)
    events = [
        ScenarioStarted(t=0, scenario="s", method="coneqsa", max_steps=10, step_seconds=10, n_questions=3),
        arrive("s-q1", 0, 0.5), arrive("s-q2", 0, 0.1),
        Enqueued(t=0, qid="s-q1", priority=2.0, status="ready"),
        Enqueued(t=0, qid="s-q2", priority=1.0, status="ready"),
        Selected(t=0, qid="s-q1", priorities={"s-q1": 2.0, "s-q2": 1.0}),
        StepTaken(t=10, qid="s-q1", step=1, pose=pose, target=(2.0, 1.0)),
        StepTaken(t=20, qid="s-q1", step=2, pose=(2.0, 1.0, 0.0)),
        arrive("s-q3", 20, 0.9),
        Enqueued(t=20, qid="s-q3", priority=3.0, status="ready"),
        Preempted(t=20, qid="s-q1", by="s-q3"),
        Selected(t=20, qid="s-q3", priorities={"s-q3": 3.0, "s-q1": 2.0, "s-q2": 1.0}),
        StepTaken(t=30, qid="s-q3", step=3, pose=(3.0, 1.0, 0.0)),
        Answered(t=30, qid="s-q3", answer="A"),
        Selected(t=30, qid="s-q1", priorities={"s-q1": 2.0, "s-q2": 1.0}),
        StepTaken(t=40, qid="s-q1", step=4, pose=(3.0, 2.0, 1.57)),
        Answered(t=40, qid="s-q1", answer="B"),
        Selected(t=40, qid="s-q2", priorities={"s-q2": 1.0}),
        Answered(t=40, qid="s-q2", answer="A", direct=True),
        ScenarioFinished(t=40, scenario="s", steps=4),
    ]
    write_log(events, path)
    return path


def test_timeline_tells_who_waited_for_whom_and_why(tmp_path):
    ep = read_episode(_hand_log(tmp_path / "s.jsonl"))
    q1, q2, q3 = ep.questions
    assert [q.label for q in ep.questions] == ["q1", "q2", "q3"]
    assert q1.runs == ((0.0, 20.0), (30.0, 40.0)) and q1.preemptions == ((20.0, "s-q3"),)
    assert [(w.t0, w.t1, w.served, w.after_preemption_by) for w in q1.waits] == [(20.0, 30.0, ("s-q3",), "s-q3")]
    assert [(w.t0, w.t1, w.served) for w in q2.waits] == [(0.0, 40.0, ("s-q1", "s-q3"))]
    assert q2.direct and q2.correct and not q1.correct and q3.steps == 1
    fig = episode_figure(ep, find_scene(ep.path, ep.scenario))  # no dataset.json: a blank plan
    assert "no scene available" in fig.texts[0].get_text()
    ax = fig.add_subplot(1, 1, 1)
    draw_timeline(ax, ep)
    texts = [t.get_text() for t in ax.texts]
    assert any("preempted by q3" in t and "waits for q3" in t for t in texts)
    assert any(t.startswith("waits for q1, q3") and "lower priority (1.00 < q1's 2.00)" in t for t in texts)
    assert any("✗ B (true A)" in t for t in texts) and any("direct" in t for t in texts)


def test_pool_priorities_follow_selections_enqueues_and_answers(tmp_path):
    ep = read_episode(_hand_log(tmp_path / "s.jsonl"))
    assert pool_at(ep, 10.0) == {"s-q1": 2.0, "s-q2": 1.0}
    assert pool_at(ep, 25.0) == {"s-q3": 3.0, "s-q1": 2.0, "s-q2": 1.0}
    assert pool_at(ep, 35.0) == {"s-q1": 2.0, "s-q2": 1.0}
    assert pool_at(ep, 40.0) == {}


def test_frames_are_subsampled_keeping_both_ends():
    assert frame_steps(5, 60) == [0, 1, 2, 3, 4, 5]
    picked = frame_steps(200, 20)
    assert len(picked) == 20 and picked[0] == 0 and picked[-1] == 200 and picked == sorted(set(picked))


@pytest.mark.slow
def test_timeline_runs_and_waits_cover_each_question_as_the_metrics_say(bench_dir):
    import csv

    rows = {(r["method"], r["scenario"], r["qid"]): r for r in csv.DictReader((bench_dir / "questions.csv").open())}
    for method in METHODS:
        for log in (bench_dir / "logs" / method).glob("*.jsonl"):
            ep = read_episode(log)
            for q in ep.questions:
                row = rows[(method, ep.scenario, q.qid)]
                assert sum(b - a for a, b in q.runs) == pytest.approx(int(row["used_steps"]) * ep.step_seconds)
                covered = sum(b - a for a, b in q.runs) + sum(w.t1 - w.t0 for w in q.waits)
                assert covered == pytest.approx(float(row["t_answer"]) - float(row["t_req"]))
                assert q.direct == (row["direct"] == "True") and q.correct == (row["correct"] == "True")


# ------------------------------------------------------------------------------------------ the commands
@pytest.mark.slow
def test_show_draws_an_episode_png(bench_dir, tmp_path):
    out = tmp_path / "episode.png"
    r = coneqsa("-q", "show", str(_log(bench_dir)), "--out", str(out))
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        assert im.format == "PNG" and im.width > 1000 and im.height > 500
    ctx = find_scene(_log(bench_dir), read_episode(_log(bench_dir)).scenario)
    assert ctx.spec is not None and ctx.init_pose is not None  # found through DIR/dataset.json


@pytest.mark.slow
def test_show_animate_writes_a_short_gif(bench_dir, tmp_path):
    out = tmp_path / "episode.gif"
    r = coneqsa("-q", "show", str(_log(bench_dir, "explore-eqa")), "--animate", "--frames", "5", "--out", str(out))
    assert r.returncode == 0, r.stderr
    with Image.open(out) as im:
        assert im.format == "GIF" and 2 <= im.n_frames <= 5 + 8  # 5 frames; the last is held 8 more


@pytest.mark.slow
def test_show_on_a_log_without_its_bench_folder_draws_a_blank_plan(bench_dir, tmp_path):
    lone = tmp_path / "lone.jsonl"
    shutil.copy(_log(bench_dir), lone)
    ep = read_episode(lone)
    ctx = find_scene(lone, ep.scenario)
    assert ctx.spec is None and "dataset" in ctx.note
    with_ds = find_scene(lone, ep.scenario, bench_dir / "dataset.json")
    assert with_ds.spec is not None


class _Doc(HTMLParser):
    """Metric cells (method, metric) -> the text of their value span in each table; every src and href; ids."""

    def __init__(self) -> None:
        super().__init__()
        self.cells: dict[tuple[str, str], list[str]] = {}
        self.deltas: dict[tuple[str, str], str] = {}
        self.alts: list[str] = []
        self.refs: list[tuple[str, str, str]] = []
        self.ids: set[str] = set()
        self.scripts = 0
        self._cell: tuple[str, str] | None = None
        self._delta: tuple[str, str] | None = None
        self._in_value = self._in_delta = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        for key in ("src", "href"):
            if key in a:
                self.refs.append((tag, key, a[key] or ""))
        if tag == "script":
            self.scripts += 1
        if tag == "img":
            self.alts.append(a.get("alt") or "")
        if tag == "td" and "data-metric" in a:
            self._cell = (a["data-method"], a["data-metric"])
        if tag == "td" and "data-delta" in a:
            self._delta = (a["data-method"], a["data-delta"])
            self.deltas[self._delta] = ""
        if tag == "span" and a.get("class") == "v" and self._cell:
            self._in_value = True
            self.cells.setdefault(self._cell, []).append("")
        if tag == "span" and a.get("class") == "d" and self._delta:
            self._in_delta = True

    def handle_endtag(self, tag):
        if tag == "span":
            self._in_value = self._in_delta = False
        if tag == "td":
            self._cell = self._delta = None

    def handle_data(self, data):
        if self._in_value and self._cell:
            self.cells[self._cell][-1] += data
        if self._in_delta and self._delta:
            self.deltas[self._delta] += data


def _check_document(text: str, summary: dict, paired: dict) -> _Doc:
    """Every table of the terminal with summary.json's numbers (DAR@arrival too) and paired.json's differences."""
    doc = _Doc()
    doc.feed(text)
    assert {"table-1", "table-2", "table-2-paper", "table-bound", "table-floor", "paired-coneqsa",
            "paired-coneqsa-paper-weights", "by-category", "by-urgency", "gallery-table"} <= doc.ids
    for method, row in summary.items():
        for metric in SUMMARY_METRICS:
            shown = doc.cells[(method, metric)]
            assert shown and all(v == f"{row[metric]:.3f}" for v in shown), (method, metric, shown)
    for base, rows in paired.items():
        for method, row in rows.items():
            if row["identical"]:
                assert (method, "identical") in doc.deltas
                continue
            for metric in ("acc", "nuwl_exact", "nuwl", "ns"):
                d, lo, hi = row[metric]
                star = "*" if lo > 0 or hi < 0 else ""
                assert doc.deltas[(method, metric)] == f"{d:+.3f}{star}", (base, method, metric)
    assert doc.scripts == 0
    for tag, key, ref in doc.refs:
        if key == "src":
            assert tag == "img" and ref.startswith("data:image/png;base64,"), ref[:40]
        else:
            assert ref.startswith("#") and ref[1:] in doc.ids, ref
    return doc


@pytest.mark.slow
def test_report_is_self_contained_and_holds_the_summary_numbers(bench_dir, report_html):
    text = report_html.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", text)
    assert "http://" not in text and "https://" not in text
    summary = json.loads((bench_dir / "summary.json").read_text())
    doc = _check_document(text, summary, json.loads((bench_dir / "paired.json").read_text()))
    thumbs = [ref for tag, key, ref in doc.refs if tag == "a" and ref.startswith("#ep-")]
    assert len(thumbs) == len(METHODS) * 2  # one per (method, scenario) episode


@pytest.mark.slow
def test_breakdowns_partition_the_questions_of_each_method(bench_dir):
    from coneqsa.bench.report import accuracy_by_category, latency_by_level, read_bench

    bench = read_bench(bench_dir)
    by_cat = accuracy_by_category(bench.questions, bench.methods)
    by_level = latency_by_level(bench.questions, bench.methods)
    for m in METHODS:
        n = bench.summary[m]["n_questions"]
        assert sum(k for _, k in by_cat[m].values()) == n
        assert sum(acc * k for acc, k in by_cat[m].values()) / n == pytest.approx(bench.summary[m]["acc"])
        assert sum(k for _, _, k in by_level[m].values()) == n
        # the NUWL term of the urgency breakdown is the headline reading's
        assert sum(term * k for _, term, k in by_level[m].values() if k) / n == pytest.approx(
            bench.summary[m]["nuwl_exact"])


@pytest.mark.slow
def test_report_marks_a_method_that_is_another_by_construction(bench_dir, report_html):
    """wo-scope is coneqsa (its tuned weight is 0): both its rows say "= coneqsa", as the terminal does."""
    text = report_html.read_text()
    paired = json.loads((bench_dir / "paired.json").read_text())
    assert paired["coneqsa"]["wo-scope"]["identical"] and not paired["coneqsa"]["wo-urgency"]["identical"]
    for table in ("table-2", "paired-coneqsa"):
        body = re.search(rf'<table id="{table}".*?</table>', text, re.DOTALL).group(0)
        assert re.search(r'</span>wo-scope <span class="same">= coneqsa</span></td>', body), table
        assert "</span>wo-urgency</td>" in body, table


@pytest.mark.slow
def test_every_method_has_its_own_colour_in_every_table(report_html):
    """One swatch colour per method wherever its name appears, no two methods alike (19 methods included)."""
    from coneqsa.bench.report_charts import method_colors
    from coneqsa.methods import method_names

    names = list(method_names())
    assert len(set(method_colors(names))) == len(names)
    seen: dict[str, set[str]] = {}
    for color, name in re.findall(r'<span class="sw" style="background:(#[0-9a-f]{6})"></span>([\w-]+)',
                                  report_html.read_text()):
        seen.setdefault(name, set()).add(color)
    assert set(BENCH_METHODS) <= set(seen)
    assert all(len(c) == 1 for c in seen.values()), seen
    assert len({next(iter(c)) for c in seen.values()}) == len(seen)


@pytest.mark.slow
def test_each_nuwl_chart_and_column_names_its_reading(report_html):
    from coneqsa.bench.report_charts import CHART_HEADS

    doc = _Doc()
    text = report_html.read_text()
    doc.feed(text)
    assert "NUWL-exact is the headline reading" in text
    assert "headline" in CHART_HEADS["nuwl_exact"] and "start rule" in CHART_HEADS["nuwl"]
    assert "printed" in CHART_HEADS["nuwl_printed"]
    assert "NUWL-exact term by urgency level" in doc.alts
    assert not any(re.search(r"\bNUWL\b(?![- ](exact|printed|\(start))", a) for a in doc.alts), doc.alts
    for head in ("NUWL-exact ↓ (headline)", "NUWL ↓ (start rule)", "NUWL-printed ↓ (printed equation)",
                 "latency s / NUWL-exact term", "DAR@arrival ↑"):
        assert html.escape(head) in text or head in text, head


# ------------------------------------------------------------------------------------------ errors
def _assert_one_line_error(r: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert r.returncode == 1
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def test_show_missing_log_is_one_readable_line(tmp_path):
    missing = tmp_path / "nope.jsonl"
    _assert_one_line_error(coneqsa("show", str(missing), "--out", str(tmp_path / "x.png")), str(missing), "not found")


@pytest.mark.slow
def test_show_malformed_logs_name_the_file_and_line(bench_dir, tmp_path):
    lines = _log(bench_dir).read_text().splitlines()
    garbage = tmp_path / "garbage.jsonl"
    garbage.write_text("\n".join([lines[0], "this is not json", *lines[1:]]) + "\n")
    _assert_one_line_error(coneqsa("show", str(garbage), "--out", str(tmp_path / "x.png")), f"{garbage}:2")
    n = next(i for i, ln in enumerate(lines) if '"step_taken"' in ln)
    step = json.loads(lines[n])
    step["pose"] = ["east", 1.0, 0.0]
    bad = tmp_path / "badfield.jsonl"
    bad.write_text("\n".join([*lines[:n], json.dumps(step), *lines[n + 1:]]) + "\n")
    _assert_one_line_error(coneqsa("show", str(bad), "--out", str(tmp_path / "x.png")), f"{bad}:{n + 1}", "pose")
    with pytest.raises(MessageError, match=re.escape(f"{bad}:{n + 1}")):
        read_episode(bad)


@pytest.mark.slow
def test_report_on_a_folder_that_is_no_bench_output(bench_dir, tmp_path):
    _assert_one_line_error(coneqsa("report", str(tmp_path)), str(tmp_path / "summary.json"), "not found")
    broken = tmp_path / "broken"
    shutil.copytree(bench_dir, broken)
    lines = (broken / "questions.csv").read_text().splitlines()
    head = lines[0].split(",")
    row = lines[2].split(",")
    row[head.index("urgency")] = "high"
    (broken / "questions.csv").write_text("\n".join([*lines[:2], ",".join(row), *lines[3:]]) + "\n")
    _assert_one_line_error(coneqsa("report", str(broken)), f"{broken / 'questions.csv'}:3", "urgency")
    shutil.copy(bench_dir / "questions.csv", broken / "questions.csv")
    paired = json.loads((broken / "paired.json").read_text())
    paired["coneqsa"]["wo-urgency"]["nuwl_exact"] = "small"
    (broken / "paired.json").write_text(json.dumps(paired))
    _assert_one_line_error(coneqsa("report", str(broken)), str(broken / "paired.json"), "wo-urgency", "nuwl_exact")


# ------------------------------------------------------------------------------------------ headless Chromium
def _chromium(*args: str, profile: Path) -> subprocess.CompletedProcess[str]:
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0"]
    return subprocess.run([str(CHROMIUM), *flags, *args], capture_output=True, text=True, timeout=120)


@pytest.mark.slow
@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium is not installed (apt-get install chromium)")
def test_report_renders_in_headless_chromium(bench_dir, report_html, tmp_path):
    url = report_html.resolve().as_uri()
    dom = _chromium("--dump-dom", url, profile=tmp_path / "profile-dom")
    assert dom.returncode == 0, dom.stderr[-2000:]
    assert "net::ERR_" not in dom.stderr and "Failed to load resource" not in dom.stderr
    summary = json.loads((bench_dir / "summary.json").read_text())
    _check_document(dom.stdout, summary, json.loads((bench_dir / "paired.json").read_text()))
    assert '<span class="same">= coneqsa</span>' in dom.stdout
    shot = tmp_path / "report.png"
    r = _chromium(f"--screenshot={shot}", "--window-size=1280,2000", "--hide-scrollbars", url,
                  profile=tmp_path / "profile-shot")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "net::ERR_" not in r.stderr
    with Image.open(shot) as im:
        assert im.format == "PNG" and im.size == (1280, 2000)
        assert len(im.convert("L").resize((64, 100)).getcolors(256)) > 10  # not a blank page


# ------------------------------------------------------------------------------------------ calibration
@pytest.mark.slow
def test_summary_carries_each_methods_calibration_as_its_logs_give_it(bench_dir):
    """Every method's block counts every answered question once, its bins partition them, and its figures are
    those recomputed here from the episode logs alone (read_log, not the bench's own path)."""
    from coneqsa.metrics import question_results, split_scenarios
    from coneqsa.metrics_calibration import answer_confidences, calibration, scored_answers
    from coneqsa.protocol import read_log

    summary = json.loads((bench_dir / "summary.json").read_text())
    assert set(summary) == set(BENCH_METHODS)
    for method, row in summary.items():
        block = row["calibration"]
        assert block["n"] == row["n_questions"]  # a complete bench answers every question
        assert [b["lo"] for b in block["bins"]] == pytest.approx([k / 10 for k in range(10)])
        assert sum(b["n"] for b in block["bins"]) == block["n"]
        assert 0.0 <= block["ece"] <= 1.0 and 0.0 <= block["brier"] <= 1.0
        assert block["direct_n"] + block["explored_n"] == block["n"]
        assert block["direct_n"] <= round(row["dar"] * row["n_questions"])  # memory's answers are among DAR's
        assert block["accuracy"] == pytest.approx(row["acc"])
        scored = []
        for log in sorted((bench_dir / "logs" / method).glob("*.jsonl")):
            for events in split_scenarios(read_log(log)):
                conf = {(log.stem, q): c for q, c in answer_confidences(events).items()}
                scored += scored_answers(question_results(events, scenario=log.stem), conf)
        again = calibration(scored).as_dict()
        assert {k: v for k, v in block.items() if k != "tau_direct"} == again
    # The sequential baselines have no Finishing Module: no threshold and no answer from memory.
    assert summary["explore-eqa"]["calibration"]["tau_direct"] is None
    assert summary["explore-eqa"]["calibration"]["direct_n"] == 0
    assert summary["coneqsa"]["calibration"]["tau_direct"] == 0.8


def test_calibration_only_adds_to_the_outputs_and_the_tables(small_bench, tmp_path):
    """Written and printed without the calibration (as before it was measured), every file and every format is
    the same, and summary.json differs only by each method's new ``calibration`` key."""
    import dataclasses

    from rich.console import Console

    from coneqsa.bench.tables import FORMATS, format_scores, print_tables, write_outputs

    ds, run, scores = small_bench
    before = [dataclasses.replace(s, calibration=None, tau_direct=None) for s in scores]
    write_outputs(run, scores, tmp_path / "now", ds)
    write_outputs(run, before, tmp_path / "before", ds)
    now_files = {p.relative_to(tmp_path / "now") for p in (tmp_path / "now").rglob("*") if p.is_file()}
    assert now_files == {p.relative_to(tmp_path / "before") for p in (tmp_path / "before").rglob("*") if p.is_file()}
    for rel in sorted(now_files - {Path("summary.json")}):
        assert (tmp_path / "now" / rel).read_bytes() == (tmp_path / "before" / rel).read_bytes(), rel
    now, old = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("now", "before"))
    assert list(now) == list(old)
    for method in old:
        assert "calibration" not in old[method]
        assert {k: v for k, v in now[method].items() if k != "calibration"} == old[method]
        assert [k for k in now[method] if k != "calibration"] == list(old[method])  # same order too
    for fmt in FORMATS[1:]:
        assert format_scores(scores, fmt) == format_scores(before, fmt), fmt
        assert len(format_scores(scores, fmt, calibration=True)) > len(format_scores(scores, fmt))

    def printed(these) -> str:
        console = Console(width=200, record=True, file=io.StringIO())
        print_tables(these, console, chance=0.3)
        return console.export_text()

    assert printed(scores) == printed(before)


def test_calibration_formats_agree_with_the_scores(small_bench):
    import csv as csv_
    import io as io_

    from coneqsa.bench.tables import format_scores

    _, _, scores = small_bench
    data = json.loads(format_scores(scores, "json", calibration=True))
    rows = {r["method"]: r for r in csv_.DictReader(io_.StringIO(format_scores(scores, "csv", calibration=True)))}
    md = format_scores(scores, "markdown", calibration=True)
    for s in scores:
        c = s.calibration
        assert data[s.method]["calibration"]["ece"] == c.ece and data[s.method]["calibration"]["n"] == c.n
        assert float(rows[s.method]["ece"]) == pytest.approx(c.ece, abs=1e-6)
        assert int(rows[s.method]["direct_n"]) == c.direct_n
        assert f"| {s.method} | {c.n} | {c.ece:.3f} | {c.brier:.3f} |" in md
    assert rows["explore-eqa"]["tau_direct"] == "" and rows["explore-eqa"]["direct_accuracy"] == ""


@pytest.mark.slow
def test_report_shows_the_calibration_table_and_the_reliability_diagrams(bench_dir, report_html):
    text = report_html.read_text(encoding="utf-8")
    summary = json.loads((bench_dir / "summary.json").read_text())
    assert '<table id="calibration">' in text and 'href="#calibration-head"' in text
    for method, row in summary.items():
        cell = re.search(rf'data-method="{re.escape(method)}" data-calibration="ece">([^<]+)<', text)
        assert cell is not None and cell.group(1) == f"{row['calibration']['ece']:.3f}"
    img = re.search(r'<img alt="reliability diagrams[^"]*" width="(\d+)" height="(\d+)" src="data:image/png;base64,',
                    text)
    assert img is not None and int(img.group(1)) > 0


def test_report_of_a_summary_without_calibration_leaves_the_section_out(bench_dir, tmp_path):
    from coneqsa.bench.report import build_report, read_bench

    old = tmp_path / "old"
    shutil.copytree(bench_dir, old, ignore=shutil.ignore_patterns("logs"))
    summary = json.loads((old / "summary.json").read_text())
    for row in summary.values():
        row.pop("calibration")
    (old / "summary.json").write_text(json.dumps(summary))
    text = build_report(read_bench(old), episode_methods=())
    assert "calibration-head" not in text and "reliability" not in text
    summary["coneqsa"]["calibration"] = {"bins": [{"lo": 0.0, "hi": 0.1, "n": 2}]}  # a non-empty bin, no means
    (old / "summary.json").write_text(json.dumps(summary))
    with pytest.raises(ValidationError, match=r"method 'coneqsa': calibration: bin 0: field 'confidence'"):
        read_bench(old)
