"""A question sent to the console (the page's form, or ``POST /api/ask``): its bytes checked before anything
reads them, then the very checks ``coneqsa ask`` makes (``runtime.redis.live_entry.question_problems``).

The body is JSON ``{"text": str, "choices": [str, ...], "user": str | null}`` of at most ``MAX_BODY`` bytes,
UTF-8. Each refusal is a ``Refusal``: the HTTP status (413 too large, 400 not UTF-8 or not JSON, 422 a field
that breaks the rules) and every problem, each naming its field. A reason never quotes what was sent.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, StrictStr
from pydantic import ValidationError as PydanticValidationError

from coneqsa.errors import Problem
from coneqsa.runtime.redis.live_entry import MAX_TEXT, question_problems

__all__ = ["MAX_BODY", "AskForm", "Refusal", "read_form", "too_large"]

#: A question of 300 characters with four choices of 80, every character escaped as \uXXXX, fits in 4 KiB x 4.
MAX_BODY = 16 * 1024
_WHERE = "question"


class AskForm(BaseModel):
    """A question as sent: text, 2 to 4 choices, who asks (optional)."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    text: StrictStr
    choices: Annotated[list[StrictStr], Field(max_length=64)]
    user: StrictStr | None = None


@dataclass(frozen=True, slots=True)
class Refusal:
    """Why a request is refused: its HTTP status and every problem."""

    status: int
    problems: tuple[Problem, ...]

    def view(self) -> dict[str, object]:
        return {"error": "question refused", "problems": [{"field": p.field, "reason": p.reason}
                                                          for p in self.problems]}


_REASONS = {"string_type": "must be a string", "list_type": "must be a list of strings", "missing": "is missing",
            "extra_forbidden": "is not a field of a question (text, choices, user)",
            "too_long": "at most 4 choices (and no more than 64 sent)", "model_type": "must be a JSON object",
            "dict_type": "must be a JSON object"}


def _problems(exc: PydanticValidationError) -> tuple[Problem, ...]:
    out = []
    for e in exc.errors(include_input=False, include_url=False):
        loc = [str(p) for p in e["loc"]]
        if loc and loc[0] not in AskForm.model_fields:  # a name the sender made up: never echoed
            loc = ["(a field not of a question)"]
        field = loc[0] + "".join(f"[{p}]" for p in loc[1:]) if loc else "(body)"
        out.append(Problem(_WHERE, field, _REASONS.get(e["type"], "is not valid")))
    return tuple(out)


def too_large(size: int | None) -> str:
    """The reason a body of ``size`` bytes (None: more than the limit, size unknown) is refused."""
    got = f"{size} bytes" if size is not None else f"more than {MAX_BODY} bytes"
    return f"the request is {got}; at most {MAX_BODY} (a question is at most {MAX_TEXT} characters)"


def read_form(body: bytes) -> AskForm | Refusal:
    """The question in ``body``, or why it is refused (see the module docstring)."""
    if len(body) > MAX_BODY:
        return Refusal(413, (Problem(_WHERE, "(body)", too_large(len(body))),))
    try:
        raw = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        return Refusal(400, (Problem(_WHERE, "(body)", f"is not UTF-8 (byte {exc.start})"),))
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, RecursionError) as exc:
        where = f" (line {exc.lineno}, column {exc.colno})" if isinstance(exc, json.JSONDecodeError) else ""
        return Refusal(400, (Problem(_WHERE, "(body)", f"is not JSON{where}"),))
    try:
        form = AskForm.model_validate(data)
    except PydanticValidationError as exc:
        return Refusal(422, _problems(exc))
    problems = question_problems(form.text, form.choices, form.user)
    return Refusal(422, tuple(problems)) if problems else form
