"""The hot path of lockstep delivery: a raw command lane over one redis-py connection, and the wire codec.

``Lane.call(*commands)`` writes the commands in one buffer and one send and reads their replies as the server sent
them (redis-py's connection and hiredis parser, without its per-command reply callbacks, pipeline
bookkeeping and pool round trip: most of the client's CPU per message in lockstep). ``entries``
reads an XREAD or XREADGROUP reply, RESP2 or RESP3.

``wire(msg)`` is the codec's canonical form (``codec.encode``: pydantic's serializer, the bytes of the
episode log's lines; non-finite floats as ``Infinity``/``NaN``, which ``decode`` reads back), and an
outbox travels as one JSON array of those.
"""

from __future__ import annotations

from typing import Any

import pydantic_core
from pydantic import TypeAdapter, ValidationError

from coneqsa.protocol.codec import AnyMessage, decode, encode
from coneqsa.protocol.envelope import Message
from coneqsa.runtime.redis._client import _redis

__all__ = ["Lane", "decode_outbox", "entries", "outbox_json", "wire"]

_OUTBOX: TypeAdapter[list[Any]] = TypeAdapter(list[AnyMessage])


def wire(msg: Message) -> bytes:
    """``msg`` as JSON for Redis; ``decode(wire(msg)) == msg``."""
    return encode(msg)


def outbox_json(outbox: list[Message]) -> bytes:
    """An outbox as one JSON array of wire-form messages."""
    return b"[" + b",".join(encode(m) for m in outbox) + b"]"


def decode_outbox(data: bytes, where: str) -> list[Message]:
    """The messages of an outbox array; a bad one fails as ``decode`` does (a ``MessageError`` naming it)."""
    try:
        return _OUTBOX.validate_json(data)
    except ValidationError:
        items = pydantic_core.from_json(data)  # slow path, for the error message only
        if not isinstance(items, list):
            return [decode(items, where=where)]  # not a list: decode's own error
        return [decode(x, where=f"{where}[{i}]") for i, x in enumerate(items)]


def entries(reply: Any) -> list[tuple[bytes, bytes, dict[bytes, bytes]]]:
    """(stream, entry id, fields) of a raw XREAD/XREADGROUP reply (nil on timeout: none)."""
    if not reply:
        return []
    out = []
    for stream, items in (reply.items() if isinstance(reply, dict) else reply):
        for eid, fields in items:
            if isinstance(fields, list):
                fields = dict(zip(fields[::2], fields[1::2], strict=True))
            out.append((stream, eid, fields or {}))
    return out


class Lane:
    """One connection taken from ``client``'s pool and kept for a loop that talks to Redis constantly.

    ``call`` returns one raw reply per command; an error reply comes back as its exception (a
    ``NoScriptError``, say) rather than being raised, so the later replies are still read. A
    connection or timeout error is raised (redis-py's types: ``translate`` them) after dropping the
    connection, which redis-py reopens on the next call.
    """

    def __init__(self, client: Any) -> None:
        self._pool = client.connection_pool
        self._response_error = _redis().exceptions.ResponseError
        self._conn: Any = None
        try:
            from hiredis import pack_command  # the redis extra's C packer: args as UTF-8, as redis-py does
        except ImportError:
            pack_command = None
        self._pack_command = pack_command

    def _packed(self, conn: Any, commands: tuple[tuple, ...]) -> bytes:
        """All the commands in one buffer: one ``send``, so the server wakes once for the lot."""
        if self._pack_command is not None:
            return b"".join(map(self._pack_command, commands))
        return b"".join(conn.pack_commands(commands))

    def call(self, *commands: tuple) -> list[Any]:
        if self._conn is None:
            self._conn = self._pool.get_connection()
        conn = self._conn
        try:
            conn.send_packed_command([self._packed(conn, commands)])
            out: list[Any] = []
            for _ in commands:
                try:
                    out.append(conn.read_response())
                except self._response_error as exc:
                    out.append(exc)
            return out
        except BaseException:
            conn.disconnect()  # never reuse a connection with replies left unread
            raise

    def close(self) -> None:
        """Give the connection back to the pool."""
        if self._conn is not None:
            self._pool.release(self._conn)
            self._conn = None
