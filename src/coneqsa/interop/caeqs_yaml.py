"""Import the authors' CAEQs benchmark (one YAML file per group) into a CAEQs dataset.

The authors' format (reference notes, section 6): ``group_id`` (a string with leading zeros, written
unquoted where YAML cannot misread it), ``scene`` (an HM3D scene directory) and ``floor``,
``init_x/init_y/init_z/init_angle`` in Habitat coordinates (y is up), and ``questions_init`` and
``questions_follow_up``, each a list of ``{question, answer, urgency}`` whose text carries the four
choices inline (``"<stem>? A) ... B) ... C) ... D) ...."``), padded with "(Do not choose this option)".

What the import promises: the group id is kept exactly as written (read from the YAML text, so
``008`` stays "008" and ``010`` is not read as an octal 8); the scene becomes an HM3D reference; the pose
maps to ``x = init_x``, ``y = init_z``, ``height = init_y``, ``yaw = init_angle``; the choices are split
out of the text with the padding kept verbatim; urgencies are kept as given; the category, which the
files do not have, is inferred by the Parser and marked ``category_inferred``; the initial questions
arrive at 0 s and each follow-up ``interval_s`` after the previous one (the authors' generator). Every
problem found is reported in one ``DatasetError`` whose rows name the file. A file is read only when it
is small and plain: at most ``MAX_YAML_BYTES``, and at most ``MAX_YAML_NODES`` values once its aliases
are expanded (an authors' file is under 1 KB and 40 values; a 450-byte "billion laughs" file expands to
10^8), so that no file can keep the import busy.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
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
from coneqsa.errors import DatasetError, Problem, shown

__all__ = ["DEFAULT_INTERVAL_S", "DEFAULT_MAX_STEPS", "MAX_YAML_BYTES", "MAX_YAML_NODES", "ImportResult",
           "category_of", "import_caeqs", "split_choices", "yaml_files"]

#: Seconds between follow-ups in the authors' generator (``interval_seconds``).
DEFAULT_INTERVAL_S = 120.0
#: The authors compute ``int(sqrt(navmesh box area) * 3)`` at run time; without the navmesh we write
#: the value their notes give for a 15 m x 12 m house. A Habitat run may recompute it.
DEFAULT_MAX_STEPS = 40
#: The largest YAML file read, and the most values (scalars, lists, mappings) it may hold with its
#: aliases expanded.
MAX_YAML_BYTES = 1_000_000
MAX_YAML_NODES = 100_000

_KEYS = ("group_id", "scene", "floor", "init_x", "init_y", "init_z", "init_angle",
         "questions_init", "questions_follow_up")
_POSE_KEYS = ("init_x", "init_y", "init_z", "init_angle")
_QUESTION_KEYS = ("question", "answer", "urgency")
# "<stem> A) a B) b C) c D) d": each letter opens a choice when it follows white space (or starts the text).
_INLINE = re.compile(r"^(?P<stem>.*?)\s*(?<!\S)A\)\s*(?P<A>.*?)\s+B\)\s*(?P<B>.*?)\s+C\)\s*(?P<C>.*?)"
                     r"\s+D\)\s*(?P<D>.*?)\s*$", re.S)


@dataclass(frozen=True)
class ImportResult:
    """The imported dataset and notes for the user (what was assumed, file by file)."""

    dataset: Dataset
    notes: tuple[str, ...]


def yaml_files(sources: Iterable[str | Path]) -> list[Path]:
    """The YAML files named, folders expanded to their ``*.yaml``/``*.yml`` files, in name order per folder."""
    out: list[Path] = []
    for src in sources:
        path = Path(src)
        if path.is_dir():
            out.extend(sorted(p for p in path.iterdir() if p.suffix in (".yaml", ".yml") and p.is_file()))
        else:
            out.append(path)
    return out


def split_choices(text: str) -> tuple[str, tuple[str, str, str, str]] | None:
    """(stem, the four choices) of a question with inline choices, or None when it has none.

    The authors end the text with a full stop after choice D; that one stop is dropped. A padding
    choice is written exactly as ``DUMMY_CHOICE`` whatever its case.
    """
    m = _INLINE.match(" ".join(text.split()))
    if m is None:
        return None
    choices = [m[k].strip() for k in LETTERS]
    if choices[3].endswith("."):
        choices[3] = choices[3][:-1].rstrip()
    choices = [DUMMY_CHOICE if c.lower() == DUMMY_CHOICE.lower() else c for c in choices]
    return m["stem"].strip(), (choices[0], choices[1], choices[2], choices[3])


def category_of(parser: Any, stem: str, choices: Sequence[str]) -> str:
    """The CAEQs category the Parser infers for a question (its ``color`` kind is a state question)."""
    kind = parser.parse(stem, [c for c in choices if c != DUMMY_CHOICE]).kind
    return "state" if kind == "color" else kind


def import_caeqs(
    sources: Iterable[str | Path],
    *,
    allow_missing_pose: bool = False,
    interval_s: float = DEFAULT_INTERVAL_S,
    max_steps: int = DEFAULT_MAX_STEPS,
    name: str = "caeqs-authors",
    split: str = "test",
    parser: Any = None,
) -> ImportResult:
    """Read the authors' YAML files (or folders of them) into one dataset that ``coneqsa validate`` accepts.

    A null initial pose is an error naming the file unless ``allow_missing_pose``: then the pose is
    (0, 0) with yaw 0, which is what the authors' generator does, and a note says so.
    """
    options = [Problem("import-caeqs", "max_steps", f"must be within [1, {MAX_STEPS}] steps, got {max_steps}")
               ] if not 1 <= max_steps <= MAX_STEPS else []
    if not 0 <= interval_s <= MAX_ARRIVAL_S:  # also refuses NaN
        options.append(Problem("import-caeqs", "interval_s",
                               f"must be within [0, {MAX_ARRIVAL_S:.0f}] s, got {interval_s}"))
    if options:
        raise DatasetError("cannot import the CAEQs YAML files", options)
    if parser is None:
        from coneqsa.reasoning.parsing import Parser

        parser = Parser()
    import yaml

    files = yaml_files(sources)
    problems: list[Problem] = []
    notes: list[str] = []
    scenarios: list[Scenario] = []
    file_of: dict[str, Path] = {}
    if not files:
        problems.append(Problem("import-caeqs", "sources", "no YAML file given or found"))
    for path in files:
        reader = _File(path, yaml, parser, allow_missing_pose, interval_s, max_steps)
        sc = reader.scenario()
        problems.extend(reader.problems)
        notes.extend(reader.notes)
        if sc is None:
            continue
        if sc.id in file_of:
            problems.append(Problem(str(path), "group_id",
                                    f"group {sc.id!r} is also the group of {file_of[sc.id]}"))
            continue
        file_of[sc.id] = path
        scenarios.append(sc)
    if not problems:
        ds = Dataset(name=name, split=split, scenarios=tuple(scenarios))
        problems.extend(_named(p, file_of) for p in dataset_problems(dump_dataset(ds).encode(), check_scenes=False))
        if not problems:
            return ImportResult(ds, tuple(notes))
    raise DatasetError(f"cannot import the CAEQs YAML files ({len(problems)} problem(s))", problems)


def _named(p: Problem, file_of: dict[str, Path]) -> Problem:
    """A validation problem of the built dataset, placed in the file its scenario came from."""
    for gid, path in file_of.items():
        if p.where.startswith(f"scenario {gid}"):
            return Problem(f"{path}: {p.where}", p.field, p.reason)
    return p


class _File:
    """One YAML file being read; collects its problems (each naming the file) and notes."""

    def __init__(self, path: Path, yaml: Any, parser: Any, allow_missing_pose: bool, interval_s: float,
                 max_steps: int) -> None:
        self.path, self.yaml, self.parser = path, yaml, parser
        self.allow_missing_pose, self.interval_s, self.max_steps = allow_missing_pose, interval_s, max_steps
        self.problems: list[Problem] = []
        self.notes: list[str] = []

    def bad(self, field: str, reason: str, where: str = "") -> None:
        self.problems.append(Problem(f"{self.path}{where}", field, reason))

    def scenario(self) -> Scenario | None:
        data, gid = self._load()
        if data is None:
            return None
        for key in sorted(set(data) - set(_KEYS)):
            self.bad(str(key), f"unknown field (expected {', '.join(_KEYS)})")
        scene = data.get("scene")
        if not isinstance(scene, str) or not scene.strip():
            self.bad("scene", f"must be an HM3D scene name such as '00007-UQuchpekHRJ', got {_show(scene)}")
        floor = data.get("floor", 0)
        if not isinstance(floor, int) or isinstance(floor, bool) or floor < 0:
            self.bad("floor", f"must be a floor index (0, 1, ...), got {_show(floor)}")
        pose = self._pose(data)
        questions = self._questions(data, gid or "?")
        if self.problems or gid is None or pose is None or not isinstance(scene, str):
            return None
        return Scenario(id=gid, scene=HabitatScene(hm3d=scene.strip(), floor=floor), max_steps=self.max_steps,
                        init_pose=pose, questions=tuple(questions))

    def _load(self) -> tuple[dict | None, str | None]:
        try:
            with self.path.open("rb") as fh:
                raw = fh.read(MAX_YAML_BYTES + 1)
            if len(raw) > MAX_YAML_BYTES:
                self.bad("(file)", f"larger than {MAX_YAML_BYTES:,} bytes; an authors' file is under 1 KB")
                return None, None
            text = raw.decode("utf-8")
        except FileNotFoundError:
            self.bad("(file)", "does not exist")
            return None, None
        except (OSError, UnicodeDecodeError) as exc:
            self.bad("(file)", f"cannot be read: {exc}")
            return None, None
        try:
            root, data = _read_yaml(self.yaml, text)
        except self.yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            at = f" at line {mark.line + 1}" if mark is not None else ""
            self.bad("(file)", f"malformed YAML{at}: {getattr(exc, 'problem', None) or exc}")
            return None, None
        except _TooLarge as exc:
            self.bad("(file)", str(exc))
            return None, None
        except RecursionError:
            self.bad("(file)", "nested too deeply to read; an authors' file nests 3 levels")
            return None, None
        if not isinstance(data, dict):
            self.bad("(file)", f"must hold a mapping of fields ({', '.join(_KEYS)}), got {_show(data)}")
            return None, None
        return data, self._group_id(root)

    def _group_id(self, root: Any) -> str | None:
        """The group id as written in the file: the raw scalar, so no YAML type rule can change it."""
        for key, value in getattr(root, "value", ()):
            if getattr(key, "value", None) == "group_id":
                raw = getattr(value, "value", None)
                if isinstance(raw, str) and raw.strip() and value.tag != "tag:yaml.org,2002:null":
                    return raw.strip()
                break
        self.bad("group_id", "missing or empty (the group's id, such as '000')")
        return None

    def _pose(self, data: dict) -> InitPose | None:
        values = {k: data.get(k) for k in _POSE_KEYS}
        missing = [k for k, v in values.items() if v is None]
        wrong = [k for k, v in values.items() if v is not None and not _is_number(v)]
        for k in wrong:
            self.bad(k, f"must be a finite number, got {_show(values[k])}")
        far = [k for k in ("init_x", "init_y", "init_z") if k not in wrong and values[k] is not None
               and abs(values[k]) > MAX_COORDINATE_M]
        for k in far:
            self.bad(k, f"must be within [-{MAX_COORDINATE_M:.0f}, {MAX_COORDINATE_M:.0f}] m, got {values[k]}")
        if wrong or far:
            return None
        if missing:
            if not self.allow_missing_pose:
                self.bad(", ".join(missing), "the initial pose is null; fix the file, or pass --allow-missing-pose "
                                             "to start at (0, 0) with yaw 0 as the authors' generator does")
                return None
            self.notes.append(f"{self.path}: null initial pose ({', '.join(missing)}); starting at (0, 0), yaw 0, "
                              "which may be off the navmesh")
            return InitPose(x=0.0, y=0.0, yaw=0.0)
        return InitPose(x=float(values["init_x"]), y=float(values["init_z"]), yaw=float(values["init_angle"]),
                        height=float(values["init_y"]))

    def _questions(self, data: dict, gid: str) -> list[Question]:
        out: list[Question] = []
        arrival = 0.0
        for key in ("questions_init", "questions_follow_up"):
            items = data.get(key)
            if items is None:
                self.bad(key, "missing (a list of {question, answer, urgency}; may be empty)")
                continue
            if not isinstance(items, list):
                self.bad(key, f"must be a list of questions, got {_show(items)}")
                continue
            for k, item in enumerate(items):
                if key == "questions_follow_up":
                    arrival += self.interval_s
                    if arrival > MAX_ARRIVAL_S:
                        self.bad("arrival_s", f"follow-up {k + 1} would arrive at {arrival:.0f} s (--interval "
                                              f"{self.interval_s:g} s after the one before); at most "
                                              f"{MAX_ARRIVAL_S:.0f} s (a day)", f" {key}[{k}]")
                        break
                q = self._question(item, f" {key}[{k}]", f"{gid}-q{len(out) + 1}", arrival, key)
                if q is not None:
                    out.append(q)
        if not out and not self.problems:
            self.bad("questions_init", "the file has no question")
        return out

    def _question(self, item: Any, where: str, qid: str, arrival: float, key: str) -> Question | None:
        if not isinstance(item, dict):
            self.bad("(question)", f"must be a mapping with {', '.join(_QUESTION_KEYS)}, got {_show(item)}", where)
            return None
        n_before = len(self.problems)
        for extra in sorted(set(item) - set(_QUESTION_KEYS)):
            self.bad(str(extra), f"unknown field (expected {', '.join(_QUESTION_KEYS)})", where)
        text, answer, urgency = item.get("question"), item.get("answer"), item.get("urgency")
        parts = None
        if not isinstance(text, str) or not text.strip():
            self.bad("question", f"must be the question text, got {_show(text)}", where)
        else:
            parts = split_choices(text)
            if parts is None:
                self.bad("question", "no inline choices 'A) ... B) ... C) ... D) ...' in "
                                     f"{_show(text)}", where)
            elif not parts[0] or not all(parts[1]):
                self.bad("question", f"an empty stem or choice in {_show(text)}", where)
        if not (isinstance(answer, str) and answer.strip() in LETTERS):
            self.bad("answer", f"must be one of A, B, C, D, got {_show(answer)}", where)
        if not (_is_number(urgency) and 0.0 <= float(urgency) <= 1.0):
            self.bad("urgency", f"must be a number in [0, 1], got {_show(urgency)}", where)
        if len(self.problems) > n_before or parts is None:
            return None
        stem, choices = parts
        return Question(id=qid, text=stem, choices=choices, answer=str(answer).strip(), urgency=float(urgency),
                        arrival_s=arrival, category=category_of(self.parser, stem, choices), category_inferred=True,
                        meta={"source": "caeqs-yaml", "file": self.path.name, "set": key.removeprefix("questions_"),
                              "original": text})


class _TooLarge(Exception):
    """A YAML document that expands to more than ``MAX_YAML_NODES`` values."""


def _read_yaml(yaml: Any, text: str) -> tuple[Any, Any]:
    """(node tree, data) of a one-document YAML text, refused (``_TooLarge``) before it is built when its
    aliases expand to more than ``MAX_YAML_NODES`` values: aliases share one node, so the expanded size is
    counted over the tree once per node, never by expanding it."""
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
        if root is not None:
            n = _expanded_size(root)
            if n > MAX_YAML_NODES:
                raise _TooLarge(f"its aliases expand it to {_count(n)} values; at most {MAX_YAML_NODES:,} are read "
                                "(an authors' file holds about 40)")
        return root, loader.construct_document(root) if root is not None else None
    finally:
        loader.dispose()


def _expanded_size(root: Any) -> int:
    """How many nodes ``root`` holds with every alias expanded, each shared node counted once per use;
    ``_TooLarge`` for a node that holds itself (an alias inside its own anchor)."""
    size: dict[int, int] = {}
    open_: set[int] = set()  # nodes whose children are being counted
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        kids = _children(node)
        if children_done:
            open_.discard(id(node))
            size[id(node)] = 1 + sum(size[id(k)] for k in kids)
            continue
        if id(node) in size:
            continue
        if id(node) in open_:
            raise _TooLarge("an alias refers to the value that holds it, so the file has no end")
        open_.add(id(node))
        stack.append((node, True))
        stack.extend((k, False) for k in kids if id(k) not in size)
    return size[id(root)]


def _children(node: Any) -> list[Any]:
    value = getattr(node, "value", None)
    if not isinstance(value, list):
        return []
    return [n for item in value for n in (item if isinstance(item, tuple) else (item,))]


def _count(n: int) -> str:
    return f"{n:,}" if n < 10**9 else f"about 10^{len(str(n)) - 1}"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _show(value: Any, limit: int = 70) -> str:
    return shown(value, limit)
