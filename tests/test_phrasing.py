"""Phrasing families: every template kind is covered, the world is worded several ways (CAEQs style
with inline choices among them), the family code never reads the agent's parser, and the parser still
understands what the generated questions ask."""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import coneqsa.dataset.phrasing as phrasing
import coneqsa.dataset.templates as templates
from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.phrasing import FAMILIES, render_question
from coneqsa.dataset.templates import TEMPLATES
from coneqsa.reasoning.parsing import Parser


class _Fixed:
    def estimate(self, text: str) -> float:
        return 0.3


@pytest.fixture(scope="module")
def test40():
    return generate_dataset("test", 40, 0)


def test_every_family_words_every_template_kind():
    kinds = {t.kind for t in TEMPLATES}
    for family in FAMILIES:
        assert kinds <= set(family.by_kind), family.name


def test_world_wording_does_not_import_the_agent():
    for module in (phrasing, templates):
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        names = [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        names += [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        assert not [n for n in names if n.startswith("coneqsa.reasoning")], module.__name__


def test_inline_choices_are_the_question_choices_in_order():
    rng = np.random.default_rng(3)
    choices = ("No", "Yes", "(Do not choose this option)", "(Do not choose this option)")
    texts = [render_question(("Is the {obj} {state}?",), "state", "", {"obj": "stove", "state": "on"}, rng,
                             choices) for _ in range(60)]
    inline = [t for t in texts if " A) " in t]
    assert inline, "the CAEQs family never came up in 60 draws"
    for t in inline:
        assert "A) No B) Yes C) (Do not choose this option) D) (Do not choose this option)" in t


def test_a_child_lead_in_always_says_child():
    rng = np.random.default_rng(5)
    own = ("For the child's sake, is the {obj} {state}?",)
    for _ in range(40):
        t = render_question(own, "state", "child", {"obj": "window", "state": "open"}, rng)
        assert "child" in t


@pytest.mark.slow
def test_generated_questions_use_several_wordings(test40):
    texts = [q.text for sc in test40.scenarios for q in sc.questions]
    own = {p.split("{")[0] for t in TEMPLATES for p in t.phrasings}
    styles = Counter()
    for t in texts:
        styles["inline"] += " A) " in t
        styles["contraction"] += "'s " in t or "'m " in t or "n't " in t or "'ve " in t
        styles["request"] += t.rstrip().endswith(".") and " A) " not in t
        styles["own"] += any(t.startswith(o) for o in own if o)
    assert all(styles[k] >= 10 for k in ("inline", "contraction", "request", "own")), styles


def test_parser_reads_the_generated_wordings(test40):
    parser = Parser(_Fixed())
    qs = [q for sc in test40.scenarios for q in sc.questions]
    kind_ok = obj_ok = 0
    for q in qs:
        p = parser.parse(q.text, q.choices)
        kind_ok += ("state" if p.kind == "color" else p.kind) == q.category
        obj_ok += p.object == q.meta["targets"][0]
    assert kind_ok >= 0.95 * len(qs) and obj_ok >= 0.95 * len(qs), (kind_ok, obj_ok, len(qs))
