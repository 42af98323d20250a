"""``coneqsa parse`` shows what the agent understood; ``coneqsa validate`` warns about ungrounded questions."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.io import save_dataset
from coneqsa.interop.grounding import ungrounded_questions

KEYS = {"scenario", "qid", "kind", "targets", "room", "scope", "urgency", "grounded", "attribute", "dependencies"}


def coneqsa(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True,
                          timeout=600)


def _with_texts(texts: dict[int, str]):
    """The 2-scene test split with some questions of the first scenario reworded."""
    ds = generate_dataset("test", 2, 0)
    sc = ds.scenarios[0]
    qs = list(sc.questions)
    for i, text in texts.items():
        qs[i] = qs[i].model_copy(update={"text": text})
    return ds.model_copy(update={"scenarios": (sc.model_copy(update={"questions": tuple(qs)}), *ds.scenarios[1:])})


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("parse") / "ds.json"
    save_dataset(_with_texts({0: "Is there a trampoline in the kitchen?",
                              1: "Where's the kids' room's teddy bear?"}), path)
    return path


@pytest.mark.slow
def test_parse_json_has_one_object_per_question(dataset):
    r = coneqsa("parse", str(dataset), "--json")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    n = sum(len(s.questions) for s in generate_dataset("test", 2, 0).scenarios)
    assert len(rows) == n and all(set(row) >= KEYS for row in rows)
    by_qid = {row["qid"]: row for row in rows}
    first = by_qid["test-000-q1"]
    assert (first["grounded"], first["kind"], first["room"], first["targets"]) == (False, "existence", "kitchen",
                                                                                   ["kitchen"])
    second = by_qid["test-000-q2"]
    assert second["kind"] == "location" and "teddy bear" in second["targets"] and second["grounded"]
    assert all(0.0 <= row["urgency"] <= 1.0 for row in rows)


@pytest.mark.slow
def test_parse_text_flags_what_it_cannot_ground(dataset):
    r = coneqsa("parse", str(dataset))
    assert r.returncode == 0, r.stderr
    flagged = [line for line in r.stdout.splitlines() if "NOT GROUNDED" in line]
    assert len(flagged) == 1 and flagged[0].strip().startswith("test-000-q1:")
    assert "not grounded" in r.stdout.splitlines()[-1]


@pytest.mark.slow
def test_validate_warns_by_question_id_and_still_accepts(dataset):
    r = coneqsa("validate", str(dataset))
    assert r.returncode == 0 and "valid" in r.stdout
    assert "test-000-q1" in r.stderr and "test-000-q2" not in r.stderr


def test_generated_world_is_fully_grounded():
    assert ungrounded_questions(generate_dataset("test", 6, 0)) == []


@pytest.mark.slow
def test_parse_of_a_missing_file_is_one_line():
    r = coneqsa("parse", "/no/such/file.json")
    assert r.returncode != 0 and "Traceback" not in r.stderr
