"""What several commands share: the choice types, the typer options, the limits and their checks.

One object per option, so that a flag spelled in two commands has one help text; the checks raise our
own errors before any work starts. Nothing heavy is imported here.
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer

from coneqsa.cli.console import err, say

__all__ = ["AGENTS", "CONFIG", "ENV", "FIGURE_SUFFIXES", "FORCE", "FORMAT", "MAX_FALLBACK_RATE", "MAX_SCENES",
           "PERCEPTION", "RESUME", "SPLITS", "VOCABULARY", "EnvKind", "Format", "Perception", "Protocol",
           "check_split", "read_config", "with_environment", "workers"]

#: The generator's splits (``coneqsa.dataset.generator.SPLITS``; a test keeps the two equal).
SPLITS: tuple[str, ...] = ("test", "val", "train")
#: Above this many scenes ``generate`` states the size it will write; above the cap it refuses.
BIG_SCENES, MAX_SCENES = 1_000, 5_000
BYTES_PER_SCENE, SECONDS_PER_SCENE = 27_000, 0.04  # measured on the default generator (README, Speed)
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


class Format(StrEnum):
    table = "table"
    markdown = "markdown"
    csv = "csv"
    json = "json"


class Protocol(StrEnum):
    ours = "ours"
    reference = "reference"


class EnvKind(StrEnum):
    builtin = "builtin"
    habitat = "habitat"


class Perception(StrEnum):
    realistic = "realistic"
    clean = "clean"
    perfect = "perfect"


PERCEPTION = typer.Option("--perception", show_default=False,
                          help="Perception profile: realistic (persistent errors, room types; the default, unless "
                          "--config's annotator.profile names one), clean (per-view errors only) or perfect; the "
                          "oracle always sees perfectly, the floors see nothing.")
RESUME = typer.Option("--resume", help="Keep the finished episodes in --out that match this run; run the rest.")
FORCE = typer.Option("--force", help="Clear the results already in --out first.")
VOCABULARY = typer.Option("--vocabulary", show_default=False,
                          help="A TOML file of extra categories (see docs/vocabulary.md) added to the built-in "
                          "household vocabulary; only those marked in_houses = true enter generated houses.")
ENV = typer.Option("--env", show_default=False,
                   help="The world: builtin (the default, unless --config's environment names one) or habitat "
                   "(habitat-sim: built-in scenes exported for it, with the built-in camera; HM3D scenes need "
                   "--config).")
FORMAT = typer.Option("--format", help="How to print the scores: a table for people, or for scripts.")
AGENTS = typer.Option("--agents", help="Robots in the team, 1 to 8: all share one Group Memory and Question Pool "
                      "and step on one clock (the method's allocation assigns them questions).")
CONFIG = typer.Option("--config", help="coneqsa.toml: which reasoning roles run on models.")
MAX_FALLBACK_RATE = typer.Option("--max-fallback-rate", min=0.0, max=1.0, show_default=False,
                                 help="With --config: exit 1 (the outputs written) when more than this share of the "
                                 "model calls fell back to the symbolic reasoner; 0 makes any fallback an error.")


def check_split(split: str, option: str = "--split") -> str:
    """``split`` when it is one of ``SPLITS``; otherwise an error naming ``option`` and the known splits."""
    from coneqsa.bench.checks import ArgumentError

    if split not in SPLITS:
        raise ArgumentError(f"{option} {split!r}: unknown split; use one of {', '.join(SPLITS)}")
    return split


def workers(asked: int, jobs: int | None = None) -> int:
    """The worker processes to use for ``jobs`` (at most one per core); a notice on stderr when fewer."""
    from coneqsa.bench.checks import workers_for

    n, notice = workers_for(asked, jobs)
    if notice:
        say(err(), notice)
    return n


def with_environment(config, env: EnvKind | None):
    """``config`` (a ``ConeqsaConfig`` or None) with the world ``--env`` names. ``--env habitat`` without a
    Habitat section in the config takes the built-in camera, level (the agent's map and the simulated
    annotator assume it), so that a run compares with the built-in simulator on the same houses; it
    needs habitat_sim importable (one line otherwise, before any work)."""
    if env is None:
        return config
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.config.backends import backend
    from coneqsa.config.models import ConeqsaConfig, EnvironmentSettings
    from coneqsa.types import CameraIntrinsics

    base = config if config is not None else ConeqsaConfig()
    if base.environment.kind == env.value:
        return config
    if config is not None and base.environment.kind != "builtin":
        raise ArgumentError(f"--env {env.value}: --config's environment is {base.environment.kind!r}; drop one")
    if env is EnvKind.builtin:
        return config
    from coneqsa.config.loader import module_installed

    habitat = backend("environment", "habitat")
    absent = [m for m in habitat.needs if not module_installed(m)]
    if absent:
        raise ArgumentError(f"--env habitat: needs {', '.join(absent)}, not installed: {habitat.install}")
    k = CameraIntrinsics()
    settings = EnvironmentSettings(kind="habitat", width=k.width, height=k.height, hfov_deg=k.hfov_deg,
                                   camera_height_m=k.height_m, tilt_deg=0.0)
    return base.model_copy(update={"environment": settings})


def read_config(path: Path | None):
    """The ``--config`` file read and checked, or None without one."""
    if path is None:
        return None
    from coneqsa.reasoning.openai.backends import read_config as read

    return read(path)
