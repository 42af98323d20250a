"""The Parser module: question text to urgency, scope, targets and structure, plus inferred dependencies.

It owns the history of parsed questions of the scenario (dependency inference links a new question
to earlier ones). It never sees the annotated urgency: its input is the text and the choices.
"""

from __future__ import annotations

from coneqsa.modules.messages import QuestionAsked, QuestionParsed
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.parsing import ParsedQuestion, Parser

__all__ = ["ParserModule"]


class ParserModule:
    def __init__(self, parser: Parser, *, infer_deps: bool = True) -> None:
        self._parser = parser
        self._infer = infer_deps
        self._history: list[tuple[str, ParsedQuestion]] = []

    def reset(self) -> None:
        self._history.clear()

    def handle(self, msg: QuestionAsked) -> QuestionParsed:
        parsed = self._parser.parse(msg.text, msg.choices)
        deps = infer_dependencies((msg.qid, parsed), self._history) if self._infer else []
        self._history.append((msg.qid, parsed))
        return QuestionParsed(msg.t, msg.qid, msg.text, msg.choices, parsed, tuple(deps))
