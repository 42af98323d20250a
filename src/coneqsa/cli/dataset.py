"""``coneqsa generate`` and ``coneqsa validate``: write a synthetic CAEQs dataset, check any one.

Plain functions, registered on the app by ``coneqsa.cli``; heavy imports stay inside them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from coneqsa.cli.console import err as _err
from coneqsa.cli.console import info as _info
from coneqsa.cli.console import out as _out
from coneqsa.cli.console import say as _say
from coneqsa.cli.console import status as _status
from coneqsa.cli.options import BIG_SCENES, BYTES_PER_SCENE, MAX_SCENES, SECONDS_PER_SCENE, VOCABULARY, check_split

__all__ = ["generate", "validate"]


def generate(
    out: Annotated[Path, typer.Option("--out", "-o", help="Dataset JSON file to write.")],
    split: Annotated[str, typer.Option(help="test, val or train (the splits' scenes are disjoint).")] = "test",
    scenes: Annotated[int, typer.Option(min=1, help=f"Number of scenarios (5 questions each), at most "
                                        f"{MAX_SCENES}.")] = 40,
    seed: Annotated[int, typer.Option(min=0, help="Seed; the same seed gives a byte-identical file.")] = 0,
    vocabulary: Annotated[Path | None, VOCABULARY] = None,
) -> None:
    """Generate a synthetic CAEQs dataset on procedurally generated houses."""
    from coneqsa.bench.checks import ArgumentError, output_file
    from coneqsa.bench.outdir import write_dataset_streamed
    from coneqsa.catalog import load_vocabulary
    from coneqsa.dataset.generator import generate_dataset

    check_split(split)
    vocab = load_vocabulary(vocabulary)
    output_file(out, "--out")
    size_mb = scenes * BYTES_PER_SCENE / 1e6
    if scenes > MAX_SCENES:
        raise ArgumentError(f"--scenes {scenes}: at most {MAX_SCENES} per file (that is about "
                            f"{MAX_SCENES * BYTES_PER_SCENE / 1e6:.0f} MB); write several files with other --seed")
    if scenes > BIG_SCENES:
        _say(_err(), f"note: {scenes} scenarios make about {size_mb:.0f} MB and take about "
                     f"{scenes * SECONDS_PER_SCENE / 60:.0f} min here")
    with _status(f"generating {scenes} scenarios"):
        ds = generate_dataset(split=split, n_scenes=scenes, seed=seed, vocabulary=vocab)
    write_dataset_streamed(ds, out)
    n_q = sum(len(s.questions) for s in ds.scenarios)
    _say(_info(), f"wrote {out}: {len(ds.scenarios)} scenarios, {n_q} questions (split {split}, seed {seed})")


def validate(path: Annotated[Path, typer.Argument(help="CAEQs dataset JSON file.")],
             vocabulary: Annotated[Path | None, VOCABULARY] = None) -> None:
    """Check a CAEQs dataset; exit 0 when valid (warnings on stderr), 1 with every problem listed otherwise."""
    from coneqsa.bench.checks import budget_warnings, existing_file
    from coneqsa.catalog import load_vocabulary
    from coneqsa.dataset.io import dataset_problems, load_dataset

    existing_file(path, "PATH", "CAEQs dataset file")
    vocab = load_vocabulary(vocabulary)
    with _status(f"checking {path}"):
        problems = dataset_problems(path, vocabulary=vocab)
        warnings = [] if problems else budget_warnings(load_dataset(path, check_scenes=False), path.parent)
    if problems:
        err = _err()
        for p in problems:
            err.print(str(p), markup=False, soft_wrap=True)
        err.print(f"{path}: {len(problems)} problem(s)", markup=False, soft_wrap=True)
        raise typer.Exit(1)
    from coneqsa.interop.grounding import ungrounded_questions

    grounding = ungrounded_questions(load_dataset(path, check_scenes=False))  # the scenes were checked above
    warnings = [*warnings, *(str(w) for w in grounding)]
    for w in warnings:
        _err().print(w, markup=False, soft_wrap=True)
    _say(_out(), f"{path}: valid" + (f" ({len(warnings)} warning(s))" if warnings else ""))
