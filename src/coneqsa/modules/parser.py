"""The Parser module: question text to urgency, scope, targets and structure, plus inferred dependencies.

It owns the history of parsed questions of the scenario (dependency inference links a new question
to earlier ones). It never sees the annotated urgency: its input is the text and the choices. It asks
one ``Understanding`` (``reasoning/port.py``) for a question's reading and dependencies together, one
request when a model serves both roles. The agent takes questions in between steps: one heard while
moving is parsed when the step is over.

A method's ``[parser]`` names a ``QuestionParser`` class (``parse(text, choices) -> ParsedQuestion``,
with an ``infer`` of its own for dependencies, else the rule below); ``rules`` is the built-in one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol.messages import IntakeReleased, Moving, QuestionAsked, QuestionParsed
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.parsing import ParsedQuestion
from coneqsa.reasoning.port import Understanding

__all__ = ["ParserModule", "RuleDependencies", "RuleParser"]


@dataclass(frozen=True, slots=True)
class RuleDependencies:
    """The offline dependency rule of ``reasoning/dependencies.py`` behind the ``DependencyInferer`` port."""

    def infer(self, new: tuple[str, ParsedQuestion], earlier: Sequence[tuple[str, ParsedQuestion]]) -> list[str]:
        return infer_dependencies(new, earlier)


class RuleParser:
    """The built-in parser (``rules``): the rule-based reading of ``reasoning/parsing.py`` with the urgency
    classifier, and ``RuleDependencies``; each bench process builds it once (the classifier is trained on
    the shipped examples), or puts its roles on the models a ``coneqsa.toml`` names."""

    Params: ClassVar[type | None] = None

    def __init__(self, params: object = None) -> None:
        pass


class ParserModule(Module):
    name = "parser"
    subscribes = (QuestionAsked, Moving, IntakeReleased)

    def __init__(self, understanding: Understanding, *, robots: int = 1) -> None:
        """``robots``: the team's size (a question waits for a step's end only while every robot moves)."""
        super().__init__()
        self._understanding = understanding
        self._history: list[tuple[str, ParsedQuestion]] = []
        self._moving_until: dict[int, float] = {}  # per robot, the end of its latest step
        self._held: list[QuestionAsked] = []
        self._robots = robots

    def state(self) -> tuple:
        return (tuple(self._history), tuple(sorted(self._moving_until.items())), tuple(self._held))

    def on_moving(self, msg: Moving) -> Outbox:
        self._moving_until[msg.robot] = msg.until
        return []

    def _busy_until(self, t: float) -> float | None:
        """When the first robot stands again, if every robot is moving at ``t`` (None: one stands)."""
        ends = [self._moving_until.get(r) for r in range(self._robots)]
        if any(u is None or t > u + 1e-9 for u in ends):
            return None
        return min(ends)  # type: ignore[type-var]

    def on_question_asked(self, msg: QuestionAsked) -> Outbox:
        until = self._busy_until(msg.t)
        if until is not None:
            first = not self._held
            self._held.append(msg)
            return [IntakeReleased(t=until)] if first else []
        return [self._parse(msg, msg.t)]

    def on_intake_released(self, msg: IntakeReleased) -> Outbox:
        held, self._held = self._held, []
        return [self._parse(q, msg.t) for q in held]

    def _parse(self, msg: QuestionAsked, t: float) -> QuestionParsed:
        p, deps = self._understanding.understand(msg.qid, msg.text, msg.choices, self._history)
        self._history.append((msg.qid, p))
        return QuestionParsed(t=t, qid=msg.qid, text=msg.text, choices=msg.choices, urgency=p.urgency,
                              scope=p.scope, kind=p.kind, targets=tuple(sorted(p.targets)), object=p.object,
                              room=p.room, room_type=p.room_type, landmark=p.landmark, attribute=p.attribute,
                              relation=p.relation, asks=p.asks, depends_on=tuple(deps),
                              grounded=p.grounded)
