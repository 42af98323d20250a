"""What people see of a live agent: which messages are its events, and one event with what the agent added.

Light on purpose (the protocol only): ``coneqsa ask`` and ``watch`` import it, and start in a moment.
"""

from __future__ import annotations

from dataclasses import dataclass

from coneqsa.protocol.envelope import Message

__all__ = ["EVENT_TYPES", "LiveEvent"]

#: Types people see of a live agent (what ``watch`` and the web console show, ``ask`` waits for).
EVENT_TYPES = frozenset({"question_asked", "question_parsed", "enqueued", "selected", "preempted", "step_taken",
                         "directly_answered", "answered"})


@dataclass(frozen=True, slots=True)
class LiveEvent:
    """One event of a live agent as people see it: a message with what the agent added to it, or a refusal.

    ``eid``: where it came from (an events-stream entry id, or a sequence number in one process). ``notes``:
    on a ``question_parsed``, what the agent did not understand of the question. ``steps`` and ``evidence``:
    on an ``answered``, the steps the agent explored for it and what it read the answer from (lines for
    people). ``recovered``: on a ``question_asked``, taken over from an agent that stopped or died.
    ``rejected``: the reasons a question (``qid``) was refused. A team's: ``robot`` on a ``selected``,
    ``preempted`` or ``step_taken``, the robot it is about; ``robots`` on an ``answered``, the robots that
    explored for it.
    """

    eid: str
    msg: Message | None = None
    notes: tuple[str, ...] = ()
    steps: int | None = None
    recovered: bool = False
    rejected: str | None = None
    qid: str = ""
    evidence: tuple[str, ...] = ()
    robot: int | None = None
    robots: tuple[int, ...] | None = None
