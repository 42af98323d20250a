"""One codec for every message: ``encode(msg) -> bytes`` and ``decode(bytes) -> msg``, exact round trips.

The wire form is canonical compact JSON (the same bytes as the episode log's lines). ``decode``
rejects an unknown ``type`` or a bad field with a ``MessageError`` that names the field.
"""

from __future__ import annotations

from typing import Annotated, Any, Union, get_args

from pydantic import Field, TypeAdapter
from pydantic import ValidationError as PydanticValidationError

from coneqsa.errors import MessageError, Problem
from coneqsa.protocol import messages as m
from coneqsa.protocol.envelope import Message

__all__ = ["MESSAGE_TYPES", "AnyMessage", "decode", "encode", "to_line"]

_KINDS: tuple[type[Message], ...] = tuple(
    getattr(m, name) for name in m.__all__
    if isinstance(getattr(m, name), type) and issubclass(getattr(m, name), Message)
)

AnyMessage = Annotated[Union[_KINDS], Field(discriminator="type")]  # noqa: UP007 - a runtime tuple of types
_ADAPTER: TypeAdapter[Any] = TypeAdapter(AnyMessage)

#: Every message type by its ``type`` string.
MESSAGE_TYPES: dict[str, type[Message]] = {
    get_args(k.model_fields["type"].annotation)[0]: k for k in _KINDS
}


def to_line(msg: Message) -> str:
    """Canonical one-line JSON of a message (no trailing newline): pydantic's compact serialisation, in
    field order, UTF-8 unescaped, non-finite floats as ``Infinity``/``NaN`` (``Message.model_config``). It
    writes a float under 1e-4 positionally, ``0.00001``, where ``json.dumps`` writes ``1e-05``; both
    decode to the same float."""
    return msg.model_dump_json()


def encode(msg: Message) -> bytes:
    return to_line(msg).encode()


def decode(data: bytes | str | dict, where: str = "") -> Message:
    """The message in ``data``; a ``MessageError`` names each bad field (``type`` for an unknown kind)."""
    try:
        if isinstance(data, dict):
            return _ADAPTER.validate_python(data)
        return _ADAPTER.validate_json(data)
    except PydanticValidationError as exc:
        problems = [_problem(where, e) for e in exc.errors()]
        raise MessageError(f"malformed message{f' at {where}' if where else ''}", problems) from None


def _problem(where: str, err: Any) -> Problem:
    loc = [str(p) for p in err["loc"]]
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        return Problem(where, "type", err["msg"])
    if loc and loc[0] in MESSAGE_TYPES:
        loc = loc[1:]
    return Problem(where, ".".join(loc) or "(message)", err["msg"])
