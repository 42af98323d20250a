"""``coneqsa import-caeqs`` and ``coneqsa import-explore-eqa``: the authors' benchmarks as CAEQs datasets.

Plain functions, registered on the app by ``coneqsa.cli``; kept apart from the commands on our own data
so that the two can change independently. The imported scenes are HM3D references: a dataset written
here validates offline, but running it needs the Habitat environment.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

__all__ = ["import_caeqs_cmd", "import_explore_eqa_cmd"]

_HABITAT_NOTE = ("its scenes are HM3D references: `coneqsa validate` checks it offline; running it needs the "
                 "Habitat environment (habitat-sim and the HM3D scenes), not the built-in simulator")


def import_caeqs_cmd(
    sources: Annotated[list[Path], typer.Argument(help="The authors' YAML files, or folders of them.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="CAEQs dataset JSON file to write.")],
    allow_missing_pose: Annotated[bool, typer.Option("--allow-missing-pose",
                                  help="Start a group with a null pose at (0, 0), yaw 0, as the authors do.")] = False,
    interval: Annotated[float, typer.Option(min=0.0, help="Seconds between follow-up questions.")] = 120.0,
    max_steps: Annotated[int, typer.Option(min=1, help="Step budget per question (the authors derive it "
                                           "from the navmesh at run time).")] = 40,
    name: Annotated[str, typer.Option(help="Dataset name.")] = "caeqs-authors",
) -> None:
    """Import the authors' CAEQs benchmark (one YAML file per group) as a CAEQs dataset."""
    from coneqsa.interop.caeqs_yaml import import_caeqs

    result = import_caeqs(sources, allow_missing_pose=allow_missing_pose, interval_s=interval,
                          max_steps=max_steps, name=name)
    _write(result, out)


def import_explore_eqa_cmd(
    questions: Annotated[Path, typer.Argument(help="Explore-EQA's questions.csv.")],
    poses: Annotated[Path, typer.Argument(help="Explore-EQA's scene_init_poses.csv.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="CAEQs dataset JSON file to write.")],
    allow_missing_pose: Annotated[bool, typer.Option("--allow-missing-pose",
                                  help="Start a scene floor without a pose at (0, 0), yaw 0.")] = False,
    urgency: Annotated[float, typer.Option(min=0.0, max=1.0,
                       help="Urgency written for every question (Explore-EQA annotates none).")] = 0.5,
    interval: Annotated[float, typer.Option(min=0.0, help="Seconds between questions of one scene floor "
                                            "(0: all at the start).")] = 0.0,
    max_steps: Annotated[int, typer.Option(min=1, help="Step budget per question.")] = 40,
    name: Annotated[str, typer.Option(help="Dataset name.")] = "explore-eqa",
) -> None:
    """Import Explore-EQA's question set (questions.csv, scene_init_poses.csv) as a CAEQs dataset."""
    from coneqsa.interop.explore_eqa_csv import import_explore_eqa

    result = import_explore_eqa(questions, poses, allow_missing_pose=allow_missing_pose, urgency=urgency,
                                interval_s=interval, max_steps=max_steps, name=name)
    _write(result, out)


def _write(result, out: Path) -> None:
    from coneqsa.cli.console import err as _err
    from coneqsa.cli.console import info as _info
    from coneqsa.dataset.io import save_dataset
    from coneqsa.errors import writing

    for note in result.notes:
        _err().print(f"warning: {note}", markup=False, soft_wrap=True)
    with writing(out):
        out.parent.mkdir(parents=True, exist_ok=True)
    save_dataset(result.dataset, out)
    ds = result.dataset
    n_q = sum(len(s.questions) for s in ds.scenarios)
    _info().print(f"wrote {out}: {len(ds.scenarios)} scenarios, {n_q} questions; {_HABITAT_NOTE}",
                  markup=False, soft_wrap=True)
