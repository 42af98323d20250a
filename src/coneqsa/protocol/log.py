"""The episode log: the ``LOGGED`` messages of an episode, one JSON line each, in delivery order."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

from coneqsa.errors import MessageError, Problem, writing
from coneqsa.protocol.codec import decode, to_line
from coneqsa.protocol.envelope import Message

__all__ = ["dump_event", "parse_event", "read_log", "write_log"]


def parse_event(line: str | bytes | dict, where: str = "") -> Message:
    """One log line (or a decoded dict) as a message; ``MessageError`` names the field on failure."""
    msg = decode(line, where)
    if not msg.LOGGED:
        raise MessageError(f"not an episode-log event{f' at {where}' if where else ''}",
                           [Problem(where, "type", f"{msg.type!r} is a bus message, not a log event")])
    return msg


def dump_event(event: Message) -> str:
    return to_line(event)


def read_log(path: str | Path) -> list[Message]:
    """All events of an episode log file; the error names the line that is malformed."""
    path = Path(path)
    if not path.is_file():
        raise MessageError(f"episode log not found: {path}", [Problem(str(path), "(file)", "does not exist")])
    return list(_iter_lines(path))


def _iter_lines(path: Path) -> Iterator[Message]:
    with path.open("rb") as fh:
        for n, raw in enumerate(fh, start=1):
            if raw.strip():
                yield parse_event(raw, where=f"{path}:{n}")


def write_log(events: Iterable[Message], path: str | Path) -> None:
    """Write ``events`` as a log file at ``path``; a failure is an ``OutputError`` naming it."""
    with writing(path):
        Path(path).write_text("".join(to_line(e) + "\n" for e in events))
