"""Checks the command line runs before any work: paths, option values, resources, and data a user may get wrong.

Every failure is an ``ArgumentError`` whose message is one line naming the option (or path) and what to
do, so that a mistake costs a second, not a finished run.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path

from coneqsa.dataset.schema import Dataset
from coneqsa.errors import ConEQsAError, DatasetError, Problem

__all__ = [
    "ArgumentError",
    "budget_warnings",
    "check_log_scene",
    "cpu_count",
    "existing_file",
    "method_list",
    "output_file",
    "step_budget",
    "workers_for",
]


class ArgumentError(ConEQsAError):
    """A command-line option or path that cannot be used; the message says which and what to do."""


def existing_file(path: Path, option: str, what: str = "file") -> Path:
    """``path`` if it is a readable file; otherwise one line naming ``option``."""
    if not path.exists():
        raise ArgumentError(f"{option} {path}: not found; pass an existing {what}")
    if path.is_dir():
        raise ArgumentError(f"{option} {path}: is a folder; pass a {what}")
    if not os.access(path, os.R_OK):
        raise ArgumentError(f"{option} {path}: cannot be read (permission denied)")
    return path


def output_file(path: Path, option: str, suffixes: Sequence[str] = ()) -> Path:
    """``path`` if a file can be written there (its folder may not exist yet); checked before any work."""
    if suffixes and path.suffix.lower() not in suffixes:
        raise ArgumentError(f"{option} {path}: use a file ending in {', '.join(suffixes)}")
    if path.is_dir():
        raise ArgumentError(f"{option} {path}: is a folder; name a file to write")
    folder = path.parent
    while not folder.exists():
        folder = folder.parent
    if not folder.is_dir():
        raise ArgumentError(f"{option} {path}: {folder} is a file, not a folder; choose another path")
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise ArgumentError(f"{option} {path}: cannot write there (permission denied); choose another path")
    return path


def cpu_count() -> int:
    """The cores this process may use (its affinity where the OS tells it)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def workers_for(asked: int, jobs: int | None = None) -> tuple[int, str | None]:
    """Worker processes to start: ``asked``, at most one per core (and per job); a notice when capped."""
    cores = cpu_count()
    if asked > cores:
        return cores, f"note: --workers {asked} is more than the {cores} core(s) here; using {cores}"
    if jobs is not None and asked > max(jobs, 1):
        return max(jobs, 1), None
    return asked, None


def method_list(text: str, known: Sequence[str], option: str = "--methods",
                every: Sequence[str] | None = None) -> list[str]:
    """Methods from 'all' (``every``: the built-in methods, so that installing a plugin never changes the
    default bench; default ``known``) or a comma-separated list: names (an empty or unknown one is an error
    listing the known) and method files (entries ending in ``.toml``, read later, where their errors name
    the file)."""
    if text.strip() == "all":
        return list(known if every is None else every)
    names = [m.strip() for m in text.split(",") if m.strip()]
    if not names:
        raise ArgumentError(f"{option} {text!r}: no method named; give 'all' or names from: {', '.join(known)}")
    unknown = [m for m in names if m not in known and not m.endswith(".toml")]
    if unknown:
        what = "method" if len(unknown) == 1 else "methods"
        raise ArgumentError(f"{option}: unknown {what} {', '.join(map(repr, unknown))}; known: {', '.join(known)} "
                            "(or a method file, *.toml)")
    if len(set(names)) != len(names):
        raise ArgumentError(f"{option} {text!r}: a method is named twice")
    return names


def resolve_methods(refs: Sequence[str], option: str = "--methods") -> list:
    """Each of ``refs`` (names or method files) resolved, every implementation loaded and parameter checked
    before any episode starts; two methods of one name are refused."""
    from coneqsa.methods import resolve

    out = [resolve(r) for r in refs]
    seen: dict[str, str] = {}
    for ref, m in zip(refs, out, strict=True):
        if m.name in seen:
            raise ArgumentError(f"{option}: {seen[m.name]!r} and {ref!r} are both called {m.name!r}; rename one "
                                "(the name labels logs and output folders)")
        seen[m.name] = ref
    return out


def check_team_poses(ds: Dataset, robots: int) -> None:
    """Refuse, before any work, a team larger than a scenario's ``init_poses`` (a ``DatasetError`` naming every
    such scenario and the field); whether each pose lies on free space is the dataset check's."""
    if robots <= 1:
        return
    problems = [Problem(f"scenario {sc.id}", "init_poses", f"lists {len(sc.init_poses)} start pose(s); a team of "
                        f"{robots} robots needs {robots} (or leave init_poses out: the seed places them)")
                for sc in ds.scenarios if sc.init_poses is not None and len(sc.init_poses) < robots]
    if problems:
        raise DatasetError(f"too few start poses for a team of {robots}", problems)


def step_budget(navigable_area_m2: float) -> int:
    """The generator's step budget of a scene, ``int(3 * sqrt(navigable area))`` (docs/design.md §4)."""
    return max(1, int(3 * math.sqrt(navigable_area_m2)))


def budget_warnings(ds: Dataset, base_dir: Path | None, factor: float = 3.0) -> list[str]:
    """A warning per scenario whose ``max_steps`` is over ``factor`` times its scene's step budget, naming the
    scenario and its questions: NS (steps over max_steps) and NUWL then read near 0 whatever the agent did."""
    from coneqsa.dataset.io import resolve_scene
    from coneqsa.sim.navgrid import NavGrid
    from coneqsa.sim.spec import SceneSpec

    out = []
    for sc in ds.scenarios:
        if not isinstance(sc.scene, SceneSpec | str):
            continue  # an HM3D reference: no built-in grid to measure
        try:
            budget = step_budget(NavGrid.from_scene(resolve_scene(sc, base_dir)).navigable_area_m2)
        except ConEQsAError:
            continue  # reported as a problem by validation
        if sc.max_steps > factor * budget:
            qids = ", ".join(q.id for q in sc.questions)
            out.append(f"warning: scenario {sc.id} (questions {qids}): max_steps {sc.max_steps} is far above the "
                       f"scene's step budget of {budget} (3 x sqrt(navigable area)); NS and NUWL will read near 0")
    return out


def check_log_scene(log: Path, dataset: Path | None) -> None:
    """Refuse to draw a log on a scene it did not run on: the log's scenario digest must be the dataset's.

    ``dataset`` None means the bench folder's dataset.json (when there is one). Logs written before the
    digest was logged carry none and are not checked."""
    from coneqsa.dataset.io import load_dataset, resolve_scene, scenario_digest
    from coneqsa.protocol import ScenarioStarted, parse_event
    from coneqsa.sim.spec import SceneSpec

    with log.open("rb") as fh:
        first = fh.readline()
    try:
        header = parse_event(first, where=f"{log}:1")
    except ConEQsAError:
        return  # the figure code reports a malformed log by name
    if not isinstance(header, ScenarioStarted) or not header.scenario_digest:
        return
    label = f"--dataset {dataset}"
    if dataset is None:
        parents = log.resolve().parents
        guess = parents[2] / "dataset.json" if len(parents) > 2 else None
        if guess is None or not guess.is_file():
            return
        dataset, label = guess, f"{guess} (the bench folder's dataset)"
    ds = load_dataset(dataset, check_scenes=False)
    sc = next((s for s in ds.scenarios if s.id == header.scenario), None)
    if sc is None:
        raise ArgumentError(f"{label}: has no scenario {header.scenario} (the scenario of {log}); "
                            "pass the dataset the run used")
    scene = resolve_scene(sc, dataset.parent) if isinstance(sc.scene, SceneSpec | str) else None
    if scenario_digest(sc, scene) != header.scenario_digest:
        raise ArgumentError(f"{label}: scenario {header.scenario} differs from the one {log} ran on "
                            "(content digests differ); pass the dataset the run used")
