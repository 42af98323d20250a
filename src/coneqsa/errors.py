"""The exception tree of coneqsa.

Every error the package raises on purpose is a ``ConEQsAError``::

    ConEQsAError
    ├── ValidationError          bad input: a dataset, scene spec, question or message
    │   ├── DatasetError         a CAEQs dataset file (carries every problem found)
    │   ├── SceneSpecError       a built-in simulator scene spec
    │   ├── MessageError         a bus message or episode-log line
    │   ├── SceneFrameError      a mesh whose up axis or units the Habitat adapter cannot trust (one line)
    │   └── VocabularyError      a vocabulary file (the built-in one or a user's): file, entry, field
    ├── NavigationError          no collision-free path, or a pose off the navigation grid
    ├── DependencyCycleError     a question dependency would close a cycle in the DAG
    ├── UnknownNameError         a method, backend or category name that does not exist
    ├── ImplementationError      a method's implementation (a plugin's, say) cannot be loaded or made, raised,
    │                            or answered outside its role's Protocol; it names the role and the code
    ├── ConformanceError         a backend (environment, annotator, reasoner) breaks its protocol
    ├── BackendUnavailableError  an optional extra (habitat, redis, openai, yolo, clip) is not installed
    └── OutputError              a file the user asked for cannot be written (also an OSError)

Messages name the field and the reason so that a user can act on them.
"""

from __future__ import annotations

import reprlib
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "BackendUnavailableError",
    "ConEQsAError",
    "ConformanceError",
    "DatasetError",
    "DependencyCycleError",
    "ImplementationError",
    "MessageError",
    "NavigationError",
    "OutputError",
    "Problem",
    "SceneFrameError",
    "SceneSpecError",
    "UnknownNameError",
    "ValidationError",
    "VocabularyError",
    "shown",
    "writing",
]


class ConEQsAError(Exception):
    """Base of every error raised on purpose by coneqsa."""


@dataclass(frozen=True)
class Problem:
    """One thing wrong with an input: where it is and why it is wrong."""

    where: str
    field: str
    reason: str

    def __str__(self) -> str:
        loc = f"{self.where}: " if self.where else ""
        return f"{loc}{self.field}: {self.reason}"


def shown(value: Any, limit: int = 60) -> str:
    """A bad value as a reason quotes it: its ``repr`` cut at ``limit`` characters, a container only a few
    items and levels deep, so that quoting a huge or deeply nested value costs nothing."""
    if isinstance(value, dict | list | tuple | set | frozenset):
        brief = reprlib.Repr()
        brief.maxlevel, brief.maxdict, brief.maxlist, brief.maxtuple = 3, 8, 8, 8
        brief.maxset, brief.maxfrozenset, brief.maxstring, brief.maxother = 8, 8, limit, limit
        text = brief.repr(value)
    else:
        text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


class ValidationError(ConEQsAError):
    """An input was rejected; ``problems`` lists every reason, not only the first."""

    def __init__(self, message: str, problems: Iterable[Problem] = ()) -> None:
        self.problems: tuple[Problem, ...] = tuple(problems)
        detail = "".join(f"\n  - {p}" for p in self.problems)
        super().__init__(f"{message}{detail}")


class DatasetError(ValidationError):
    """A CAEQs dataset is malformed or inconsistent with its scenes."""


class SceneSpecError(ValidationError):
    """A scene spec for the built-in simulator is malformed."""


class MessageError(ValidationError):
    """A bus message or an episode-log line is malformed."""


class SceneFrameError(ValidationError):
    """A scene mesh whose up axis or units cannot be trusted: one line naming the file and what is wrong."""

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path, self.reason = Path(path), reason
        self.problems = (Problem("HabitatEnv", "scene", reason),)
        ConEQsAError.__init__(self, f"scene {self.path.name}: {reason}")

    def __reduce__(self) -> tuple[type[SceneFrameError], tuple[str, str]]:
        return type(self), (str(self.path), self.reason)


class VocabularyError(ValidationError):
    """A vocabulary file is malformed: one line naming the file, the entry and the field."""

    def __init__(self, path: str, entry: str, field: str, reason: str) -> None:
        self.path, self.entry, self.field, self.reason = path, entry, field, reason
        where = ": ".join(x for x in (path, entry, field) if x)
        ValidationError.__init__(self, f"{where}: {reason}")
        self.problems = (Problem(path, f"{entry}.{field}" if entry and field else entry or field, reason),)

    def __reduce__(self) -> tuple[type[VocabularyError], tuple[str, str, str, str]]:
        return type(self), (self.path, self.entry, self.field, self.reason)


class ConformanceError(ConEQsAError):
    """A backend breaks the contract of its protocol (see ``envs/checker.py``, ``reasoning/checker.py``)."""


class NavigationError(ConEQsAError):
    """A requested pose cannot be reached or is not on free space."""


class DependencyCycleError(ConEQsAError):
    """Adding a dependency edge would create a cycle in the question DAG."""


class ImplementationError(ConEQsAError):
    """A method's implementation cannot be loaded (not installed, does not import, not a class) or made,
    raised while an episode ran, or answered outside its role's Protocol; the message names the role, the
    implementation and where it comes from. The episode it ran in fails; the others go on."""


class UnknownNameError(ConEQsAError, KeyError):
    """A name looked up in a table of choices does not exist; the message lists those that do."""

    def __init__(self, kind: str, name: str, known: Iterable[str]) -> None:
        self.kind, self.name, self.known = kind, name, tuple(sorted(known))
        super().__init__(f"unknown {kind} {name!r}; known: {', '.join(self.known)}")

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0])


class BackendUnavailableError(ConEQsAError, ImportError):
    """An optional backend was asked for but its extra is not installed."""

    def __init__(self, backend: str, extra: str, cause: str = "") -> None:
        hint = f"pip install 'coneqsa[{extra}]'"
        why = f" ({cause})" if cause else ""
        super().__init__(f"the {backend} backend needs the '{extra}' extra{why}: {hint}")


class OutputError(ConEQsAError, OSError):
    """A file or folder the user asked for could not be written: the path and the system's reason (a full
    disk's write error names no file by itself)."""

    def __init__(self, path: str | Path, reason: str, errno: int | None = None) -> None:
        self.path, self.reason = Path(path), reason
        OSError.__init__(self, errno, reason, str(path))

    def __str__(self) -> str:
        return f"cannot write {self.path}: {self.reason}"

    def __reduce__(self) -> tuple[type[OutputError], tuple[str, str, int | None]]:
        return type(self), (str(self.path), self.reason, self.errno)  # crosses to the process that reports it


@contextmanager
def writing(path: str | Path) -> Iterator[None]:
    """Run the block that writes ``path``; an ``OSError`` in it (ENOSPC, EACCES, EROFS, ...) becomes an
    ``OutputError`` naming ``path`` (one raised further in, naming a file inside it, passes as it is)."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        raise OutputError(path, exc.strerror or str(exc) or type(exc).__name__, exc.errno) from exc
