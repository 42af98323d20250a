"""Import Explore-EQA's question set (``questions.csv`` and ``scene_init_poses.csv``) into a CAEQs dataset.

``questions.csv`` has one question per row: ``scene``, ``floor``, ``question``, ``choices`` (a Python
list literal of four strings, padded with "(Do not choose this option)"), ``answer`` (a letter) and
optionally ``question_formatted`` and ``label``; ``scene_init_poses.csv`` has ``scene_floor`` (``<scene>_<floor>``)
and ``init_x/init_y/init_z/init_angle`` in Habitat coordinates. Fields are read with the ``csv`` module
and the choices with ``ast.literal_eval``, so a choice holding an apostrophe, a comma or quotes stays
whole (Explore-EQA's own loader splits the list text on "'," and cuts such choices).

One scenario per scene floor, its questions in file order, arriving ``interval_s`` apart (0: all at
the start). Explore-EQA has no urgency: every question gets ``urgency`` (a constant, recorded in
``meta``). Its ``label`` column is kept in ``meta``; the category is inferred by the Parser and marked.
"""

from __future__ import annotations

import ast
import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from coneqsa.dataset.io import dataset_problems, dump_dataset
from coneqsa.dataset.schema import (
    DUMMY_CHOICE,
    LETTERS,
    MAX_ARRIVAL_S,
    MAX_COORDINATE_M,
    MAX_STEPS,
    Dataset,
    HabitatScene,
    InitPose,
    Question,
    Scenario,
)
from coneqsa.errors import DatasetError, Problem
from coneqsa.interop.caeqs_yaml import DEFAULT_MAX_STEPS, ImportResult, category_of

__all__ = ["DEFAULT_URGENCY", "import_explore_eqa", "parse_choices"]

#: Explore-EQA annotates no urgency; this middle value is written for every question unless told otherwise.
DEFAULT_URGENCY = 0.5
_QUESTION_COLUMNS = ("scene", "floor", "question", "choices", "answer")
_POSE_COLUMNS = ("scene_floor", "init_x", "init_y", "init_z", "init_angle")


def parse_choices(text: str) -> tuple[str, ...] | None:
    """The choices of a ``choices`` cell (a Python or JSON list of strings), or None if it is not one."""
    try:
        value = ast.literal_eval(text.strip())
    except (ValueError, SyntaxError, MemoryError, RecursionError):
        return None
    if not isinstance(value, list | tuple) or not all(isinstance(c, str) for c in value):
        return None
    return tuple(DUMMY_CHOICE if c.strip().lower() == DUMMY_CHOICE.lower() else c.strip() for c in value)


def import_explore_eqa(
    questions_csv: str | Path,
    poses_csv: str | Path,
    *,
    allow_missing_pose: bool = False,
    urgency: float = DEFAULT_URGENCY,
    interval_s: float = 0.0,
    max_steps: int = DEFAULT_MAX_STEPS,
    name: str = "explore-eqa",
    split: str = "test",
    parser: Any = None,
) -> ImportResult:
    """Read both CSV files into one dataset that ``coneqsa validate`` accepts; every problem names its file and row."""
    options = [Problem("import-explore-eqa", "max_steps", f"must be within [1, {MAX_STEPS}] steps, got {max_steps}")
               ] if not 1 <= max_steps <= MAX_STEPS else []
    if not 0 <= interval_s <= MAX_ARRIVAL_S:  # also refuses NaN
        options.append(Problem("import-explore-eqa", "interval_s",
                               f"must be within [0, {MAX_ARRIVAL_S:.0f}] s, got {interval_s}"))
    if options:
        raise DatasetError("cannot import the Explore-EQA CSV files", options)
    if parser is None:
        from coneqsa.reasoning.parsing import Parser

        parser = Parser()
    qpath, ppath = Path(questions_csv), Path(poses_csv)
    problems: list[Problem] = []
    notes: list[str] = []
    poses = _read_poses(ppath, problems)
    rows = _read_rows(qpath, _QUESTION_COLUMNS, problems)
    grouped: dict[str, list[Question]] = {}
    scene_of: dict[str, HabitatScene] = {}
    for n, row in rows:
        where = f"{qpath} row {n}"
        q = _question(row, where, parser, urgency, problems)
        if q is None:
            continue
        scene, floor = row["scene"].strip(), int(row["floor"])
        key = f"{scene}_{floor}"
        qs = grouped.setdefault(key, [])
        scene_of[key] = HabitatScene(hm3d=scene, floor=floor)
        qs.append(q.model_copy(update={"id": f"{key}-q{len(qs) + 1}", "arrival_s": len(qs) * interval_s}))
    scenarios = []
    for key, qs in grouped.items():
        pose = poses.get(key)
        if pose is None:
            if not allow_missing_pose:
                problems.append(Problem(str(ppath), "scene_floor", f"no initial pose for {key!r} (asked by "
                                        f"{qpath}); add it, or pass --allow-missing-pose to start at (0, 0)"))
                continue
            notes.append(f"{ppath}: no initial pose for {key!r}; starting at (0, 0), yaw 0")
            pose = InitPose(x=0.0, y=0.0, yaw=0.0)
        scenarios.append(Scenario(id=key, scene=scene_of[key], max_steps=max_steps, init_pose=pose,
                                  questions=tuple(qs)))
    if not problems and not scenarios:
        problems.append(Problem(str(qpath), "(file)", "holds no question"))
    if not problems:
        ds = Dataset(name=name, split=split, scenarios=tuple(scenarios))
        problems.extend(Problem(f"{qpath}: {p.where}", p.field, p.reason)
                        for p in dataset_problems(dump_dataset(ds).encode(), check_scenes=False))
        if not problems:
            return ImportResult(ds, tuple(notes))
    raise DatasetError(f"cannot import the Explore-EQA CSV files ({len(problems)} problem(s))", problems)


def _read_rows(path: Path, columns: Sequence[str], problems: list[Problem]) -> list[tuple[int, dict[str, str]]]:
    """(data row number from 1, row) of a CSV file with the given columns; problems name the file."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:  # a spreadsheet may add a BOM
            reader = csv.DictReader(fh)
            missing = [c for c in columns if c not in (reader.fieldnames or ())]
            if missing:
                problems.append(Problem(str(path), "(header)", f"missing column(s) {', '.join(missing)}; "
                                        f"found {', '.join(reader.fieldnames or ()) or 'nothing'}"))
                return []
            out = []
            for n, row in enumerate(reader, start=1):
                if None in row or any(row.get(c) is None for c in columns):
                    problems.append(Problem(f"{path} row {n}", "(row)", "has a different number of fields "
                                            f"than the header ({len(reader.fieldnames or ())})"))
                    continue
                out.append((n, row))
            return out
    except FileNotFoundError:
        problems.append(Problem(str(path), "(file)", "does not exist"))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        problems.append(Problem(str(path), "(file)", f"cannot be read as CSV: {exc}"))
    return []


def _read_poses(path: Path, problems: list[Problem]) -> dict[str, InitPose]:
    poses: dict[str, InitPose] = {}
    for n, row in _read_rows(path, _POSE_COLUMNS, problems):
        where = f"{path} row {n}"
        try:
            x, y, z, angle = (float(row[c]) for c in _POSE_COLUMNS[1:])
        except ValueError:
            x = y = z = angle = math.nan
        if not all(math.isfinite(v) for v in (x, y, z, angle)):
            problems.append(Problem(where, "init_x, init_y, init_z, init_angle", "must all be finite numbers, got "
                                    f"{[row[c] for c in _POSE_COLUMNS[1:]]}"))
            continue
        if max(abs(x), abs(y), abs(z)) > MAX_COORDINATE_M:
            problems.append(Problem(where, "init_x, init_y, init_z", f"must be within [-{MAX_COORDINATE_M:.0f}, "
                                    f"{MAX_COORDINATE_M:.0f}] m, got {[row[c] for c in _POSE_COLUMNS[1:4]]}"))
            continue
        key = row["scene_floor"].strip()
        if key in poses:
            problems.append(Problem(where, "scene_floor", f"{key!r} has a pose on an earlier row"))
            continue
        poses[key] = InitPose(x=x, y=z, yaw=angle, height=y)
    return poses


def _question(row: dict[str, str], where: str, parser: Any, urgency: float,
              problems: list[Problem]) -> Question | None:
    before = len(problems)
    if not row["scene"].strip():
        problems.append(Problem(where, "scene", "is empty"))
    if not row["floor"].strip().isdigit():
        problems.append(Problem(where, "floor", f"must be a floor index (0, 1, ...), got {row['floor']!r}"))
    text = row["question"].strip()
    if not text:
        problems.append(Problem(where, "question", "is empty"))
    choices = parse_choices(row["choices"])
    if choices is None or len(choices) != 4 or not all(choices):
        problems.append(Problem(where, "choices", "must be a list of four non-empty strings such as "
                                f"\"['Yes', 'No', '(Do not choose this option)', '(Do not choose this option)']\", "
                                f"got {row['choices'][:80]!r}"))
    answer = row["answer"].strip()
    if answer not in LETTERS:
        problems.append(Problem(where, "answer", f"must be one of A, B, C, D, got {row['answer']!r}"))
    if len(problems) > before or choices is None:
        return None
    meta = {"source": "explore-eqa-csv", "urgency": "constant"}
    if row.get("label"):
        meta["label"] = row["label"].strip()
    return Question(id="q", text=text, choices=choices, answer=answer, urgency=urgency, arrival_s=0.0,
                    category=category_of(parser, text, choices), category_inferred=True, meta=meta)
