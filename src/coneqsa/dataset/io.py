"""Reading, checking and writing CAEQs datasets (docs/design.md §4).

``load_dataset`` reports every problem of a file in one ``DatasetError``, each row saying where it is
("scenario <id>" or "scenario <id> question <qid>"), which field, and why, so that a person can fix a
hand-written file in one pass. Scenes may be inline specs or paths relative to the dataset file; with
``check_scenes`` they are loaded, checked for consistency, and each initial pose must be navigable.
``dump_dataset`` writes the canonical text: equal datasets give byte-identical output, and
``dump_dataset(load_dataset(text)) == text`` for text that ``dump_dataset`` wrote.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError as PydanticValidationError

from coneqsa.catalog import Vocabulary
from coneqsa.dataset.schema import (
    DATASET_FORMAT,
    DUMMY_CHOICE,
    LETTERS,
    MAX_ARRIVAL_S,
    MAX_COORDINATE_M,
    MAX_STEPS,
    QUESTION_CATEGORIES,
    Dataset,
    HabitatScene,
    InitPose,
    Scenario,
)
from coneqsa.errors import ConEQsAError, DatasetError, Problem, SceneSpecError, shown, writing
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.spec import SceneSpec, read_scene, scene_problems

__all__ = [
    "dataset_problems",
    "dump_dataset",
    "load_dataset",
    "resolve_scene",
    "save_dataset",
    "scenario_digest",
    "with_inline_scenes",
]

_SCENE_FORMAT_HINT = "coneqsa-scene"


# ------------------------------------------------------------------------------------------ public
def load_dataset(source: str | Path | bytes, *, check_scenes: bool = True,
                 base_dir: str | Path | None = None, vocabulary: Vocabulary | None = None) -> Dataset:
    """Parse and check a CAEQs dataset; raise ``DatasetError`` listing every problem found.

    ``source`` is a file path (``Path``, or a ``str`` not starting with "{"), or the JSON text itself
    (``bytes``, or a ``str`` starting with "{"). Relative scene paths resolve against ``base_dir``,
    by default the dataset file's folder (the working directory for text). Scene objects are of the
    categories of ``vocabulary`` (default the built-in one).
    """
    result = _check(source, check_scenes=check_scenes, base_dir=base_dir, vocabulary=vocabulary)
    if result.problems or result.dataset is None:
        raise DatasetError(f"invalid CAEQs dataset ({result.label})", result.problems)
    return result.dataset


def dataset_problems(source: str | Path | bytes, *, check_scenes: bool = True,
                     base_dir: str | Path | None = None, vocabulary: Vocabulary | None = None) -> list[Problem]:
    """Every problem ``load_dataset`` would report, in file order; empty when the dataset is valid."""
    return _check(source, check_scenes=check_scenes, base_dir=base_dir, vocabulary=vocabulary).problems


def dump_dataset(ds: Dataset) -> str:
    """Canonical JSON text of a dataset (scenes as stored: inline specs stay inline, paths stay paths)."""
    data = ds.model_dump(mode="json")
    for sc in data["scenarios"]:
        for q in sc["questions"]:
            q["meta"] = _sorted_keys(q["meta"])
    return json.dumps(data, indent=1, ensure_ascii=False) + "\n"


def save_dataset(ds: Dataset, path: str | Path) -> None:
    """Write ``dump_dataset(ds)`` to ``path``; a failure is an ``OutputError`` naming it."""
    with writing(path):
        Path(path).write_text(dump_dataset(ds), encoding="utf-8")


def resolve_scene(scenario: Scenario, base_dir: str | Path | None = None,
                  vocabulary: Vocabulary | None = None) -> SceneSpec:
    """The scene spec of a scenario: the inline one, or the file its path names (relative to ``base_dir``).

    Raises ``SceneSpecError`` for a bad scene file and ``DatasetError`` for an HM3D reference, which
    has no built-in spec.
    """
    scene = scenario.scene
    if isinstance(scene, SceneSpec):
        return scene
    if isinstance(scene, HabitatScene):
        why = (f"an HM3D reference ({scene.hm3d}, floor {scene.floor}) runs only on the Habitat environment "
               "(habitat-sim with the HM3D scenes), not on the built-in simulator")
        raise DatasetError(f"scenario {scenario.id} has no built-in scene",
                           [Problem(f"scenario {scenario.id}", "scene", why)])
    path = _scene_path(scene, base_dir)
    if not path.is_file():
        raise DatasetError(f"scenario {scenario.id}: scene file not found", [Problem(
            f"scenario {scenario.id}", "scene", f"scene file {str(path)!r} does not exist")])
    return read_scene(path, vocabulary)


def scenario_digest(scenario: Scenario, scene: SceneSpec | None = None) -> str:
    """Content digest of a scenario (first 16 hex of the sha256 of its canonical JSON), its scene as
    ``scene`` when given, so that a scene stored inline or as a file gives the same digest."""
    sc = scenario if scene is None else scenario.model_copy(update={"scene": scene})
    text = json.dumps(_sorted_keys(sc.model_dump(mode="json")), separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def with_inline_scenes(ds: Dataset, base_dir: str | Path | None = None,
                       vocabulary: Vocabulary | None = None) -> Dataset:
    """The same dataset with every scene path replaced by the spec it names (HM3D references kept)."""
    scenarios = tuple(
        sc.model_copy(update={"scene": resolve_scene(sc, base_dir, vocabulary)}) if isinstance(sc.scene, str) else sc
        for sc in ds.scenarios)
    return ds.model_copy(update={"scenarios": scenarios})


# ------------------------------------------------------------------------------------------ checking
@dataclass
class _Result:
    label: str
    dataset: Dataset | None = None
    problems: list[Problem] = field(default_factory=list)


@dataclass(frozen=True)
class _Loc:
    """Where a problem is, as a Problem ``where`` plus a sort key in file order."""

    where: str
    order: tuple[int, int]


class _Names:
    """Maps positions in the raw JSON to the ids people know the scenarios and questions by."""

    def __init__(self, raw: Any) -> None:
        self.raw_scenarios = raw.get("scenarios") if isinstance(raw, dict) else None
        if not isinstance(self.raw_scenarios, list):
            self.raw_scenarios = []

    def scenario(self, i: int) -> _Loc:
        sc = self._item(self.raw_scenarios, i)
        sid = sc.get("id") if isinstance(sc, dict) else None
        name = f"scenario {sid}" if isinstance(sid, str) and sid else f"scenarios[{i}]"
        return _Loc(name, (i, -1))

    def question(self, i: int, j: int) -> _Loc:
        base = self.scenario(i)
        sc = self._item(self.raw_scenarios, i)
        qs = sc.get("questions") if isinstance(sc, dict) else None
        q = self._item(qs, j)
        qid = q.get("id") if isinstance(q, dict) else None
        name = f"question {qid}" if isinstance(qid, str) and qid else f"questions[{j}]"
        return _Loc(f"{base.where} {name}", (i, j))

    @staticmethod
    def _item(seq: Any, i: int) -> Any:
        return seq[i] if isinstance(seq, list) and 0 <= i < len(seq) else None


def _check(source: str | Path | bytes, *, check_scenes: bool, base_dir: str | Path | None,
           vocabulary: Vocabulary | None = None) -> _Result:
    text, label, default_dir, read_problem = _read(source)
    result = _Result(label)
    if read_problem is not None:
        result.problems.append(read_problem)
        return result
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        result.problems.append(Problem(label, "(file)",
                                       f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"))
        return result
    except RecursionError:
        result.problems.append(Problem(label, "(file)", f"nested too deeply to read{_deep_at(text)}; a CAEQs "
                                                        f"file nests about 10 levels"))
        return result
    header = _header_problems(raw)
    if header:
        result.problems.extend(header)
        return result
    names = _Names(raw)
    rows: list[tuple[tuple[int, int], Problem]] = []
    try:
        result.dataset = Dataset.model_validate(raw)
    except PydanticValidationError as exc:
        rows.extend(_structural_problems(exc, raw, names))
    scene_dir = Path(base_dir) if base_dir is not None else default_dir
    rows.extend(_semantic_problems(names, check_scenes=check_scenes, base_dir=scene_dir, vocabulary=vocabulary))
    rows.sort(key=lambda r: r[0])
    result.problems = [p for _, p in rows]
    if result.problems:
        result.dataset = None
    return result


def _read(source: str | Path | bytes) -> tuple[str, str, Path, Problem | None]:
    """(text, label for messages, folder for relative scene paths, problem reading it)."""
    if isinstance(source, bytes):
        try:
            return source.decode("utf-8"), "dataset", Path.cwd(), None
        except UnicodeDecodeError as exc:
            return "", "dataset", Path.cwd(), Problem("dataset", "(file)", f"not UTF-8 text: {exc.reason}")
    if isinstance(source, str) and source.lstrip().startswith("{"):
        return source, "dataset", Path.cwd(), None
    path = Path(source)
    label = str(path)
    try:
        return path.read_bytes().decode("utf-8"), label, path.parent, None
    except FileNotFoundError:
        return "", label, path.parent, Problem(label, "(file)", "file not found")
    except UnicodeDecodeError as exc:
        return "", label, path.parent, Problem(label, "(file)", f"not UTF-8 text: {exc.reason}")
    except OSError as exc:
        return "", label, path.parent, Problem(label, "(file)", f"cannot read: {exc.strerror or exc}")


def _header_problems(raw: Any) -> list[Problem]:
    """Problems that make the rest meaningless: not an object, not CAEQs, or another version."""
    if not isinstance(raw, dict):
        return [Problem("dataset", "(root)", f"expected a JSON object, got {_json_type(raw)}")]
    fmt = raw.get("format", DATASET_FORMAT)
    if fmt != DATASET_FORMAT:
        hint = " (this is a scene spec, not a dataset)" if fmt == _SCENE_FORMAT_HINT else ""
        return [Problem("dataset", "format", f"expected {DATASET_FORMAT!r}, got {fmt!r}{hint}")]
    version = raw.get("version", 1)
    if version != 1 or isinstance(version, bool):
        return [Problem("dataset", "version",
                        f"unsupported version {version!r}; this coneqsa reads version 1")]
    return []


def _structural_problems(exc: PydanticValidationError, raw: dict,
                         names: _Names) -> Iterator[tuple[tuple[int, int], Problem]]:
    errors = exc.errors()
    # A failing list item makes pydantic also report its list as too short; the item's error suffices.
    failing = {tuple(e["loc"][:k]) for e in errors for k in range(len(e["loc"]))
               if isinstance(e["loc"][k], int)}
    for err in errors:
        loc = tuple(err["loc"])
        if err["type"] == "too_short" and loc in failing:
            continue
        mapped = _map_loc(loc, raw, names)
        if mapped is None:
            continue
        where, path, reason = mapped
        if err["type"] == "meta_value":  # the validator names the place inside ``meta``
            path, reason = err["ctx"]["path"], err["ctx"]["reason"]
        yield where.order, Problem(where.where, path, reason or _reason(err, path))


def _map_loc(loc: tuple, raw: dict, names: _Names) -> tuple[_Loc, str, str | None] | None:
    """(where, field, reason override) of a pydantic error location.

    None for the errors of a scene union member that the raw value was not meant to be.
    """
    if len(loc) < 2 or loc[0] != "scenarios" or not isinstance(loc[1], int):
        return _Loc("dataset", (-1, -1)), _field_path(loc) or "(root)", None
    i = loc[1]
    rest = loc[2:]
    if len(rest) >= 2 and rest[0] == "questions" and isinstance(rest[1], int):
        return names.question(i, rest[1]), _field_path(rest[2:]) or "(question)", None
    if rest and rest[0] == "scene" and len(rest) >= 2:
        raw_sc = names.raw_scenarios[i]
        raw_scene = raw_sc.get("scene") if isinstance(raw_sc, dict) else None
        branch = _scene_branch(raw_scene)
        if branch is None:
            if rest[1] != "str":  # every member failed on a value of the wrong kind: one row is enough
                return None
            return names.scenario(i), "scene", ("expected an inline scene spec, a path to one or an HM3D "
                                                f"reference, got {_json_type(raw_scene)} {_short(raw_scene)}")
        if rest[1] != branch:
            return None
        return names.scenario(i), _field_path(("scene", *rest[2:])), None
    return names.scenario(i), _field_path(rest) or "(scenario)", None


def _scene_branch(raw_scene: Any) -> str | None:
    """Which member of ``SceneSpec | HabitatScene | str`` a raw scene value is meant to be."""
    if isinstance(raw_scene, str):
        return "str"
    if isinstance(raw_scene, dict):
        return HabitatScene.__name__ if "hm3d" in raw_scene else SceneSpec.__name__
    return None


def _field_path(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


_TYPE_WORDS = {"string": "a string", "float": "a number", "int": "an integer", "bool": "true or false",
               "dict": "an object", "model": "an object", "tuple": "a list", "list": "a list"}


def _reason(err: dict, path: str) -> str:
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    leaf = path.rsplit(".", 1)[-1]
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return "unknown field (not part of CAEQs version 1)"
    if kind in ("too_short", "too_long"):
        n = len(value) if isinstance(value, list | tuple | str) else ctx.get("actual_length")
        if leaf == "choices":
            return f"must have exactly 4 choices, got {n}"
        if kind == "too_short":
            return f"needs at least {ctx.get('min_length')} item(s), got {n}"
        return f"allows at most {ctx.get('max_length')} item(s), got {n}"
    if kind == "literal_error":
        if leaf == "answer":
            return f"must be one of {', '.join(LETTERS)}, got {_short(value)}"
        if leaf == "category":
            return f"unknown category {_short(value)}; known: {', '.join(QUESTION_CATEGORIES)}"
        return f"must be {ctx.get('expected')}, got {_short(value)}"
    if kind == "finite_number":
        return f"must be a finite number, got {_short(value)}"
    if kind in ("greater_than_equal", "less_than_equal", "greater_than", "less_than") and _is_number(value):
        if leaf == "urgency":
            return f"must be within [0, 1], got {value}"
        if leaf == "arrival_s":
            return f"arrival time must be within [0, {MAX_ARRIVAL_S:.0f}] s (a day), got {value}"
        if leaf in ("x", "y", "height") and "init_pose" in path:
            return f"must be within [-{MAX_COORDINATE_M:.0f}, {MAX_COORDINATE_M:.0f}] m, got {value}"
        if leaf == "max_steps":
            return f"must be within [1, {MAX_STEPS}] steps, got {value}"
        bound = {"greater_than_equal": ">=", "less_than_equal": "<=", "greater_than": ">", "less_than": "<"}
        limit = next(iter(ctx.values()), "?")
        return f"must be {bound[kind]} {limit}, got {value}"
    if kind.endswith(("_type", "_parsing")):
        want = _TYPE_WORDS.get(kind.split("_")[0], kind.split("_")[0])
        return f"wrong type: expected {want}, got {_json_type(value)} {_short(value)}"
    if kind == "string_too_short":
        return "must not be empty"
    return f"{err['msg']} (got {_short(value)})"


def _semantic_problems(names: _Names, *, check_scenes: bool, base_dir: Path,
                       vocabulary: Vocabulary | None = None) -> Iterator[tuple[tuple[int, int], Problem]]:
    """Consistency that the models cannot express: unique ids and choices, scenes, navigable poses."""
    seen_scenarios: dict[str, int] = {}
    scenes = _SceneCache(base_dir, vocabulary)
    for i, sc in enumerate(names.raw_scenarios):
        if not isinstance(sc, dict):
            continue
        here = names.scenario(i)
        sid = sc.get("id")
        if isinstance(sid, str):
            if sid in seen_scenarios:
                yield here.order, Problem(here.where, "id",
                                          f"duplicate scenario id {sid!r} (first used by "
                                          f"scenarios[{seen_scenarios[sid]}])")
            else:
                seen_scenarios[sid] = i
        yield from _question_problems(names, i, sc.get("questions"))
        if check_scenes:
            yield from _scene_problems(here, sc, scenes)


def _question_problems(names: _Names, i: int, questions: Any) -> Iterator[tuple[tuple[int, int], Problem]]:
    if not isinstance(questions, list):
        return
    seen: dict[str, int] = {}
    for j, q in enumerate(questions):
        if not isinstance(q, dict):
            continue
        here = names.question(i, j)
        qid = q.get("id")
        if isinstance(qid, str):
            if qid in seen:
                yield here.order, Problem(here.where, "id", f"duplicate question id {qid!r} in this scenario "
                                                            f"(first used by questions[{seen[qid]}])")
            else:
                seen[qid] = j
        choices = q.get("choices")
        if not (isinstance(choices, list) and all(isinstance(c, str) for c in choices)):
            continue
        first: dict[str, int] = {}
        for k, text in enumerate(choices):
            if text == DUMMY_CHOICE:
                continue
            if text in first:
                a, b = _letter(first[text]), _letter(k)
                yield here.order, Problem(here.where, "choices",
                                          f"choice {text!r} appears twice (choices {a} and {b})")
            else:
                first[text] = k
        answer = q.get("answer")
        if len(choices) == 4 and answer in LETTERS and choices[LETTERS.index(answer)] == DUMMY_CHOICE:
            yield here.order, Problem(here.where, "answer", f"answer {answer} points at the dummy choice "
                                                            f"{DUMMY_CHOICE!r}")


def _scene_problems(here: _Loc, sc: dict, scenes: _SceneCache) -> Iterator[tuple[tuple[int, int], Problem]]:
    raw_scene = sc.get("scene")
    try:
        spec, problems, path = scenes.get(raw_scene, here.where)
    except _NotBuiltIn:
        return
    for p in problems:
        yield here.order, p
    if spec is None or problems:
        return
    grid = scenes.grid(spec, path)
    if grid is None:
        return
    poses = [("init_pose", sc.get("init_pose"))]
    if isinstance(sc.get("init_poses"), list):  # a team's start poses (not a list: the structural pass says so)
        poses += [(f"init_poses[{i}]", p) for i, p in enumerate(sc["init_poses"])]
    for name, raw in poses:
        try:
            pose = InitPose.model_validate(raw)
        except PydanticValidationError:
            continue  # reported by the structural pass
        problem = _pose_problem(pose, grid, spec)
        if problem is not None:
            yield here.order, Problem(here.where, name, problem)


def _pose_problem(pose: InitPose, grid: Any, spec: SceneSpec) -> str | None:
    """Why ``pose`` cannot start a robot in ``spec`` (off its free space, or cut off from its main area)."""
    if not grid.is_free(pose.x, pose.y):
        room = spec.room_at(pose.x, pose.y)
        why = f"in room {room.id!r}, too close to a wall or an object" if room else "outside every room"
        try:
            nx, ny = grid.nearest_free(pose.x, pose.y)
            hint = f"; nearest free point ({nx:.2f}, {ny:.2f})"
        except ConEQsAError:
            hint = ""
        return f"({pose.x:.2f}, {pose.y:.2f}) is not navigable in scene {spec.id!r} ({why}){hint}"
    if grid.component_of(pose.x, pose.y) != 0:
        return (f"({pose.x:.2f}, {pose.y:.2f}) is in a free pocket of scene {spec.id!r} cut off from its main "
                "navigable area")
    return None


class _NotBuiltIn(Exception):
    """The scenario's scene is an HM3D reference or malformed: nothing to check here."""


class _SceneCache:
    """Loads each scene file once and builds each navigation grid once per dataset check."""

    def __init__(self, base_dir: Path, vocabulary: Vocabulary | None = None) -> None:
        self.base_dir, self.vocabulary = base_dir, vocabulary
        self._files: dict[Path, tuple[SceneSpec | None, list[Problem]]] = {}
        self._grids: dict[Path, NavGrid | None] = {}

    def get(self, raw_scene: Any, where: str) -> tuple[SceneSpec | None, list[Problem], Path | None]:
        """(spec, its problems, the file it came from: None for an inline spec)."""
        if isinstance(raw_scene, dict) and "hm3d" not in raw_scene:
            try:
                spec = SceneSpec.model_validate(raw_scene)
            except PydanticValidationError:
                raise _NotBuiltIn from None  # reported by the structural pass
            problems = [Problem(where, f"scene.{p.field}", p.reason)
                        for p in scene_problems(spec, where, self.vocabulary)]
            return spec, problems, None
        if not isinstance(raw_scene, str):
            raise _NotBuiltIn
        if not raw_scene.strip():
            return None, [Problem(where, "scene", "the scene path is empty")], None
        path = _scene_path(raw_scene, self.base_dir)
        if path not in self._files:
            self._files[path] = self._load(path)
        spec, problems = self._files[path]
        return spec, [Problem(where, p.field, p.reason) for p in problems], path

    def _load(self, path: Path) -> tuple[SceneSpec | None, list[Problem]]:
        if not path.is_file():
            return None, [Problem("", "scene", f"scene file {str(path)!r} does not exist")]
        try:
            return read_scene(path, self.vocabulary), []
        except SceneSpecError as exc:
            return None, [Problem("", _scene_field(p.field), f"{p.reason} (in {path})") for p in exc.problems]
        except (OSError, UnicodeDecodeError) as exc:
            return None, [Problem("", "scene", f"cannot read scene file {str(path)!r}: {exc}")]

    def grid(self, spec: SceneSpec, path: Path | None) -> NavGrid | None:
        """The navigation grid of a spec, built once per scene file (inline specs are each their own)."""
        if path is not None and path in self._grids:
            return self._grids[path]
        try:
            grid: NavGrid | None = NavGrid.from_scene(spec)
        except ConEQsAError:
            grid = None
        if path is not None:
            self._grids[path] = grid
        return grid


def _scene_field(field_name: str) -> str:
    return "scene" if field_name in ("", "(root)") else f"scene.{field_name}"


def _scene_path(scene: str, base_dir: str | Path | None) -> Path:
    path = Path(scene)
    if not path.is_absolute():
        path = Path(base_dir if base_dir is not None else Path.cwd()) / path
    return path


# ------------------------------------------------------------------------------------------ helpers
def _sorted_keys(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _sorted_keys(value[k]) for k in sorted(value)}
    if isinstance(value, list):
        return [_sorted_keys(v) for v in value]
    return value


def _letter(k: int) -> str:
    return LETTERS[k] if k < len(LETTERS) else f"#{k + 1}"


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _json_type(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, int | float):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    if isinstance(value, dict):
        return "object"
    return type(value).__name__


def _short(value: Any, limit: int = 60) -> str:
    return shown(value, limit)


def _deep_at(text: str, limit: int = 64) -> str:
    """`` (more than <limit> levels deep at line L column C)``: where ``text`` first nests deeper than
    ``limit``, counting brackets outside strings; read only for a file too deep to parse."""
    depth = 0
    for m in _TOKENS.finditer(text):
        tok = m.group()
        if tok in ("[", "{"):
            depth += 1
            if depth > limit:
                line = text.count("\n", 0, m.start()) + 1
                column = m.start() - text.rfind("\n", 0, m.start())
                return f" (more than {limit} levels deep at line {line} column {column})"
        elif tok in ("]", "}"):
            depth -= 1
    return ""


_TOKENS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')
