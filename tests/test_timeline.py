"""The per-question timeline of an episode log: its layer (no bench, no drawing) and its scheduling input."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import coneqsa.timeline
from coneqsa.bench.figures import draw_timeline, scheduling_table
from coneqsa.protocol import (
    Answered,
    Enqueued,
    QuestionArrived,
    ScenarioFinished,
    ScenarioStarted,
    Selected,
    StepTaken,
    write_log,
)
from coneqsa.timeline import read_episode

#: What the timeline may build on: the bottom layers and the metrics beside it.
ALLOWED = {"coneqsa.errors", "coneqsa.types", "coneqsa.memo", "coneqsa.protocol", "coneqsa.dataset.schema",
           "coneqsa.metrics"}  # memo: the protocol's blob digests use it (bottom layer, imports errors only)


def _imported_modules(path: Path) -> set[str]:
    """Every module named by an import statement anywhere in ``path`` (lazy imports in functions too)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_timeline_imports_only_the_bottom_layers():
    mods = _imported_modules(Path(coneqsa.timeline.__file__))
    ours = {m for m in mods if m.split(".")[0] == "coneqsa"}
    assert ours <= ALLOWED, ours - ALLOWED
    assert not any(m.split(".")[0] == "matplotlib" for m in mods)


def test_importing_the_timeline_loads_no_bench_drawing_or_method_code():
    code = ("import sys, coneqsa.timeline; print(' '.join(m for m in sys.modules "
            "if m.split('.')[0] in ('coneqsa', 'matplotlib')))")
    loaded = set(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                check=True).stdout.split())
    assert "coneqsa.timeline" in loaded
    assert {m for m in loaded if not m.startswith("coneqsa.protocol.")} - {"coneqsa", "coneqsa.timeline"} <= ALLOWED


def _two_question_log(path: Path, method: str) -> Path:
    """q1 explores one step while q2 (lower priority) waits, then both are answered."""
    def arrive(q: str, u: float) -> QuestionArrived:
        return QuestionArrived(t=0, qid=q, text=f"question {q}?", choices=("a", "b", "c", "d"), answer="A",
                               urgency=u, category="existence", max_steps=10)

    write_log([
        ScenarioStarted(t=0, scenario="s", method=method, max_steps=10, step_seconds=10, n_questions=2),
        arrive("s-q1", 0.5), arrive("s-q2", 0.1),
        Enqueued(t=0, qid="s-q1", priority=2.0, status="ready"),
        Enqueued(t=0, qid="s-q2", priority=1.0, status="ready"),
        Selected(t=0, qid="s-q1", priorities={"s-q1": 2.0, "s-q2": 1.0}),
        StepTaken(t=10, qid="s-q1", step=1, pose=(1.0, 1.0, 0.0)),
        Answered(t=10, qid="s-q1", answer="A"),
        Selected(t=10, qid="s-q2", priorities={"s-q2": 1.0}),
        StepTaken(t=20, qid="s-q2", step=2, pose=(2.0, 1.0, 0.0)),
        Answered(t=20, qid="s-q2", answer="A"),
        ScenarioFinished(t=20, scenario="s", steps=2),
    ], path)
    return path


def _wait_texts(ep) -> list[str]:
    from matplotlib.figure import Figure

    ax = Figure().add_subplot(1, 1, 1)
    draw_timeline(ax, ep)
    return [t.get_text() for t in ax.texts]


def test_the_scheduling_rule_is_looked_up_by_the_logs_method(tmp_path):
    log = _two_question_log(tmp_path / "s.jsonl", "explore-eqa")
    told = read_episode(log, scheduling=scheduling_table())
    untold = read_episode(log)
    assert told.scheduling == "fifo" and untold.scheduling is None
    assert any("FIFO order" in t for t in _wait_texts(told))
    assert not any("FIFO order" in t for t in _wait_texts(untold))
    assert any("lower priority (1.00 < q1's 2.00)" in t for t in _wait_texts(untold))
    other = read_episode(_two_question_log(tmp_path / "o.jsonl", "not-a-method"), scheduling=scheduling_table())
    assert other.scheduling is None


def test_position_is_the_rank_of_arrival(tmp_path):
    ep = read_episode(_two_question_log(tmp_path / "s.jsonl", "coneqsa"))
    assert [ep.position(q.qid) for q in ep.questions] == [0, 1]
    assert ep.position("s-q9") == 2
