"""The command line's consoles and its process state (--quiet, --debug), shared by every command module."""

from __future__ import annotations

from contextlib import AbstractContextManager, nullcontext
from typing import TYPE_CHECKING

from rich.console import Console

if TYPE_CHECKING:
    from rich.progress import Progress

__all__ = ["STATE", "CliState", "err", "info", "out", "progress", "say", "status"]


class CliState:
    """What the options anywhere on the command line set for this process."""

    debug: bool = False
    quiet: bool = False
    argv: tuple[str, ...] = ()


STATE = CliState()


def out() -> Console:
    """Results (tables, figures written): printed even with --quiet."""
    return Console(highlight=False)


def info() -> Console:
    """Chatter for people (what was written where, timings), on stderr: silenced by --quiet."""
    return Console(stderr=True, quiet=STATE.quiet, highlight=False)


def err() -> Console:
    return Console(stderr=True, highlight=False)


def say(console: Console, text: str, *, wrap: bool = True) -> None:
    """Plain text (no markup); ``wrap`` folds it at the console width, errors stay one line (``wrap=False``)."""
    console.print(text, markup=False, soft_wrap=not wrap)


def status(text: str) -> AbstractContextManager[object]:
    """A spinner saying ``text`` on stderr while the block runs; nothing with --quiet."""
    return err().status(text, spinner="dots") if not STATE.quiet else nullcontext()


def progress() -> Progress:
    """A progress bar on stderr (description, bar, done of total, time); disabled by --quiet."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=err(), disable=STATE.quiet, transient=False)
