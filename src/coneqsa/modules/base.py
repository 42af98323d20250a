"""The shape of every module: the messages it subscribes to and ``handle(message) -> outbox``.

A module owns its state and reads nothing else: no clock (time comes in the messages), no other
module's state, no shared object. Handlers are deterministic, so a module's state is a fold over its
inputs, and idempotent: a message delivered twice (same id) is handled once.
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

from coneqsa.protocol.envelope import Message
from coneqsa.protocol.evidence import QuestionView
from coneqsa.protocol.messages import EvidenceRequested, QuestionParsed

__all__ = ["Module", "Outbox"]

Outbox = list[Message]


class Module:
    """Base of the paper's modules. Subclasses set ``name`` and ``subscribes`` and define ``on_<type>``
    methods, one per subscribed message type (``on_question_asked`` for ``question_asked``)."""

    name: ClassVar[str] = ""
    subscribes: ClassVar[tuple[type[Message], ...]] = ()

    def __init__(self) -> None:
        self._handled: set[str] = set()
        self._question_views: dict[str, tuple[QuestionParsed, QuestionView]] = {}
        self._dispatch: dict[str, Callable[[Any], Outbox]] = {
            k.model_fields["type"].default: getattr(self, f"on_{k.model_fields['type'].default}")
            for k in self.subscribes
        }

    def handle(self, msg: Message) -> Outbox:
        """Handle one message; a message already handled (same non-empty id) changes nothing."""
        if msg.id:
            if msg.id in self._handled:
                return []
            self._handled.add(msg.id)
        fn = self._dispatch.get(msg.type)
        if fn is None:
            return []
        to = msg.__dict__.get("to")  # a field, when the type has one (getattr would raise inside pydantic)
        if to is not None and to != self.name:
            return []
        return fn(msg)

    def ask_evidence(self, t: float, purpose: str, *questions: QuestionParsed) -> EvidenceRequested:
        """A request to Group Memory for one snapshot per question; the reply comes back with ``purpose``."""
        views = tuple(self.question_view(q) for q in questions)
        return EvidenceRequested(t=t, requester=self.name, purpose=purpose, questions=views)

    def question_view(self, q: QuestionParsed) -> QuestionView:
        """``q.view()``, built once per parsed message (a frozen message always gives the same view)."""
        hit = self._question_views.get(q.qid)
        if hit is None or hit[0] is not q:
            if len(self._question_views) > 256:
                self._question_views.clear()
            hit = self._question_views[q.qid] = (q, q.view())
        return hit[1]

    def state(self) -> Sequence[Any]:
        """The module's state as plain data (for replay checks); subclasses list their fields."""
        return ()

    def fingerprint(self) -> str:
        """A digest of ``state()`` and of the messages handled: equal folds give equal fingerprints."""
        blob = pickle.dumps((tuple(self.state()), sorted(self._handled)), protocol=5)
        return hashlib.sha256(blob).hexdigest()
