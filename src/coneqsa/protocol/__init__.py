"""The wire protocol: every message between modules and every episode-log event, one type system.

``messages`` holds the types, ``envelope`` the fields every message carries and the phases that
order one moment, ``evidence`` what reasoners may see, ``blobs`` the references for large arrays,
``codec`` the one encoder/decoder and ``log`` the episode log files.
"""

from coneqsa.protocol.blobs import ArrayDigests, BlobRef, BlobStore, MemoryBlobStore, get_array, put_array
from coneqsa.protocol.codec import MESSAGE_TYPES, AnyMessage, decode, encode, to_line
from coneqsa.protocol.envelope import SCHEMA_VERSION, Message, Phase
from coneqsa.protocol.evidence import (
    EvidenceSnapshot,
    FrontierView,
    MapSummary,
    MemoryItemView,
    QuestionView,
    TrackView,
)
from coneqsa.protocol.log import dump_event, parse_event, read_log, write_log
from coneqsa.protocol.messages import *  # noqa: F403 - the message types are the package's vocabulary
from coneqsa.protocol.messages import __all__ as _message_names

#: The episode log's event types (what metrics read); any of them is an ``Event``.
Event = Message

__all__ = [
    "MESSAGE_TYPES", "SCHEMA_VERSION", "AnyMessage", "ArrayDigests", "BlobRef", "BlobStore", "Event",
    "EvidenceSnapshot", "FrontierView", "MapSummary", "MemoryBlobStore", "MemoryItemView", "Message", "Phase",
    "QuestionView",
    "TrackView", "decode", "dump_event", "encode", "get_array", "parse_event", "put_array", "read_log",
    "to_line", "write_log", *_message_names,
]
