"""The ``coneqsa`` command line: generate and validate CAEQs data, draw scenes, run and score methods.

Heavy imports happen inside each command so that ``coneqsa --help`` stays instant. Errors of our own
print as one readable line (``--debug`` shows the traceback); bad datasets list every problem.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from coneqsa.errors import ConEQsAError, ValidationError

app = typer.Typer(
    name="coneqsa",
    help="Embodied Questions Answering: the ConEQsA framework and the CAEQs benchmark, offline by default.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


class _State:
    debug: bool = False
    quiet: bool = False


_state = _State()


def _out() -> Console:
    return Console(quiet=_state.quiet, highlight=False)


def _err() -> Console:
    return Console(stderr=True, highlight=False)


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print only results and errors.")] = False,
) -> None:
    _state.debug, _state.quiet = debug, quiet


@app.command()
def generate(
    out: Annotated[Path, typer.Option("--out", "-o", help="Dataset JSON file to write.")],
    split: Annotated[str, typer.Option(help="test or val (val scenes are disjoint from test's).")] = "test",
    scenes: Annotated[int, typer.Option(min=1, help="Number of scenarios (5 questions each).")] = 40,
    seed: Annotated[int, typer.Option(help="Seed; the same seed gives a byte-identical file.")] = 0,
) -> None:
    """Generate a synthetic CAEQs dataset on procedurally generated houses."""
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.dataset.io import save_dataset

    with _err().status(f"generating {scenes} scenarios", spinner="dots") if not _state.quiet else _null():
        ds = generate_dataset(split=split, n_scenes=scenes, seed=seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_dataset(ds, out)
    n_q = sum(len(s.questions) for s in ds.scenarios)
    _out().print(f"wrote {out}: {len(ds.scenarios)} scenarios, {n_q} questions (split {split}, seed {seed})")


@app.command()
def validate(path: Annotated[Path, typer.Argument(help="CAEQs dataset JSON file.")]) -> None:
    """Check a CAEQs dataset; exit 0 when valid, 1 with every problem listed otherwise."""
    from coneqsa.dataset.io import dataset_problems

    problems = dataset_problems(path)
    if problems:
        err = _err()
        for p in problems:
            err.print(str(p), markup=False)
        err.print(f"{path}: {len(problems)} problem(s)", markup=False)
        raise typer.Exit(1)
    _out().print(f"{path}: valid")


@app.command()
def scene(
    out: Annotated[Path, typer.Option("--out", "-o", help="PNG file to write.")],
    seed: Annotated[int, typer.Option(help="Scene seed.")] = 0,
    spec: Annotated[Path | None, typer.Option(help="Draw this scene-spec JSON instead of generating one.")] = None,
    save_spec: Annotated[Path | None, typer.Option(help="Also write the scene spec JSON here.")] = None,
) -> None:
    """Draw a top-down picture of a generated (or hand-written) house: rooms, doors, objects."""
    from coneqsa.sim.scenegen import generate_scene
    from coneqsa.sim.spec import read_scene, write_scene
    from coneqsa.sim.topdown import save_scene_image

    s = read_scene(spec) if spec is not None else generate_scene(seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_scene_image(s, out)
    if save_spec is not None:
        write_scene(s, save_spec)
    _out().print(f"wrote {out} (scene {s.id}: {len(s.rooms)} rooms, {len(s.objects)} objects)")


class _null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def main() -> None:
    """Entry point: run the app, turning our own errors into one readable line and exit code 1."""
    try:
        app()
    except ValidationError as exc:
        if _state.debug:
            raise
        _err().print(str(exc), markup=False)
        sys.exit(1)
    except ConEQsAError as exc:
        if _state.debug:
            raise
        _err().print(f"error: {exc}", markup=False)
        sys.exit(1)


if __name__ == "__main__":
    main()
