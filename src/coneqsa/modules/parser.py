"""The Parser module: question text to urgency, scope, targets and structure, plus inferred dependencies.

It owns the history of parsed questions of the scenario (dependency inference links a new question
to earlier ones). It never sees the annotated urgency: its input is the text and the choices. A parser
whose roles share one model (``combined``) reads a question and its dependencies in one request. The
agent takes questions in between steps: one heard while moving is parsed when the step is over.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol.messages import IntakeReleased, Moving, QuestionAsked, QuestionParsed
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.parsing import ParsedQuestion
from coneqsa.reasoning.port import DependencyInferer, QuestionParser

__all__ = ["ParserModule", "RuleDependencies"]


@dataclass(frozen=True, slots=True)
class RuleDependencies:
    """The offline dependency rule of ``reasoning/dependencies.py`` behind the ``DependencyInferer`` port."""

    def infer(self, new: tuple[str, ParsedQuestion], earlier: Sequence[tuple[str, ParsedQuestion]]) -> list[str]:
        return infer_dependencies(new, earlier)


class ParserModule(Module):
    name = "parser"
    subscribes = (QuestionAsked, Moving, IntakeReleased)

    def __init__(self, parser: QuestionParser, dependencies: DependencyInferer | None = None) -> None:
        super().__init__()
        self._parser = parser
        self._deps = dependencies
        self._history: list[tuple[str, ParsedQuestion]] = []
        self._moving_until: float | None = None
        self._held: list[QuestionAsked] = []

    def state(self) -> tuple:
        return (tuple(self._history), self._moving_until, tuple(self._held))

    def on_moving(self, msg: Moving) -> Outbox:
        self._moving_until = msg.until
        return []

    def on_question_asked(self, msg: QuestionAsked) -> Outbox:
        if self._moving_until is not None and msg.t <= self._moving_until + 1e-9:
            first = not self._held
            self._held.append(msg)
            return [IntakeReleased(t=self._moving_until)] if first else []
        return [self._parse(msg, msg.t)]

    def on_intake_released(self, msg: IntakeReleased) -> Outbox:
        held, self._held = self._held, []
        return [self._parse(q, msg.t) for q in held]

    def _parse(self, msg: QuestionAsked, t: float) -> QuestionParsed:
        if getattr(self._parser, "combined", False):  # one model reads it and its dependencies at once
            p, deps = self._parser.understand(msg.qid, msg.text, msg.choices, self._history)  # type: ignore[attr-defined]
        else:
            p = self._parser.parse(msg.text, msg.choices)
            deps = self._deps.infer((msg.qid, p), self._history) if self._deps is not None else []
        self._history.append((msg.qid, p))
        return QuestionParsed(t=t, qid=msg.qid, text=msg.text, choices=msg.choices, urgency=p.urgency,
                              scope=p.scope, kind=p.kind, targets=tuple(sorted(p.targets)), object=p.object,
                              room=p.room, room_type=p.room_type, landmark=p.landmark, attribute=p.attribute,
                              relation=p.relation, asks=p.asks, depends_on=tuple(deps),
                              grounded=p.grounded)
