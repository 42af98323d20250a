"""benchmarks/parser_sample.py reads files in the authors' YAML shape (written here, never the sample)."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

_SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "parser_sample.py"
_FILE = """group_id: '901'
scene: 00999-AbCdEfGhIjK
floor: 0
init_x: 1.0
init_y: 0.1
init_z: -2.0
init_angle: 0.5
questions_init:
- question: Which room holds the guitar? A) The office B) The bedroom C) The hallway
    D) The kitchen.
  answer: B
  urgency: 0.2
- question: 'Is the kettle on? A) Yes B) No C) (Do not choose this option) D) (Do not choose this option).'
  answer: B
  urgency: 0.9
questions_follow_up:
- question: How many towels hang in the bathroom? A) One B) Two C) Three D) Four.
  answer: A
  urgency: 0.2
"""


def _module():
    spec = importlib.util.spec_from_file_location("parser_sample", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_reader_folds_lines_and_unquotes(tmp_path):
    path = tmp_path / "G901-00999.yaml"
    path.write_text(_FILE, encoding="utf-8")
    rows = _module().read_questions(path)
    assert [(r[0], r[1], r[3]) for r in rows] == [("questions_init", 0, 0.2), ("questions_init", 1, 0.9),
                                                 ("questions_follow_up", 0, 0.2)]
    assert rows[0][2].endswith("C) The hallway D) The kitchen.") and rows[1][2].startswith("Is the kettle on?")


def test_script_prints_the_figures(tmp_path, capsys):
    (tmp_path / "G901-00999.yaml").write_text(_FILE, encoding="utf-8")
    assert _module().main(["parser_sample.py", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "3 questions" in out and "urgency MAE" in out and "urgency level acc" in out


def test_an_asked_thing_is_covered_by_the_right_category_or_a_truthful_flag():
    from coneqsa.reasoning.parsing import Parser
    from coneqsa.reasoning.urgency import UrgencyClassifier

    cover = _module().asked_coverage
    parser = Parser(UrgencyClassifier.from_examples())
    scarf = parser.parse("Where is my scarf?")
    assert cover(scarf, ("scarf",))[0] and not cover(scarf, ("towel",))[0]  # towel is in the catalog
    stove = parser.parse("Is the stove on?")
    assert cover(stove, ("stove",)) == (True, "stove -> stove") and not cover(stove, ("oven",))[0]
    anchored = dataclasses.replace(stove, object="sofa", unknown="cushions")
    assert not cover(anchored, ("cushion",))[0]  # grounded on a thing that is not the asked one
