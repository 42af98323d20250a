"""What a question on the live ask stream must be: its fields checked strictly before anything reads them.

``coneqsa ask`` writes ``{qid, text, choices, user?}`` with ``choices`` a JSON list. The live agent admits an
entry only when it has exactly these fields, each UTF-8, ``qid`` an id of at most 64 letters, digits, '_',
'.' or '-', ``choices`` a JSON list of 2 to 4 strings (a JSON string is not a list of its letters), and the
text, choices and user within the bounds of ``question_problems``; otherwise every problem is listed, each
naming its field, and the question is refused with them (never parsed). Question text is data: bounded,
no control or invisible characters, so ``watch`` can print it.
"""

from __future__ import annotations

import unicodedata
from collections.abc import Collection, Mapping, Sequence
from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field, Json, StrictStr
from pydantic import ValidationError as PydanticValidationError

from coneqsa.dataset.schema import DUMMY_CHOICE
from coneqsa.errors import Problem, ValidationError
from coneqsa.protocol.messages import QuestionAsked

__all__ = ["MAX_CHOICE", "MAX_CHOICES", "MAX_TEXT", "MAX_USER", "QID_PATTERN", "admit", "check_question",
           "question_problems"]

MAX_TEXT = 300
MAX_CHOICE = 80
MAX_CHOICES = 4
MAX_USER = 32
QID_PATTERN = r"^[A-Za-z0-9_.-]{1,64}$"
_WHERE = "ask entry"


def _bad_chars(s: str) -> bool:
    return any(unicodedata.category(c) in ("Cc", "Cf", "Cs", "Co", "Cn") for c in s)


def question_problems(text: str, choices: Sequence[str], user: str | None = None) -> list[Problem]:
    """Every reason a question is refused: text length and characters, 2-4 choices, the user name."""
    out = []
    if not text.strip():
        out.append(Problem("question", "text", "is empty"))
    if len(text) > MAX_TEXT:
        out.append(Problem("question", "text", f"{len(text)} characters; at most {MAX_TEXT}"))
    if _bad_chars(text):
        out.append(Problem("question", "text", "contains control or invisible characters"))
    if not 2 <= len(choices) <= MAX_CHOICES:
        out.append(Problem("question", "choices", f"{len(choices)} given; 2 to {MAX_CHOICES} needed"))
    for i, c in enumerate(choices):
        if not c.strip() or len(c) > MAX_CHOICE or _bad_chars(c) or c.strip() == DUMMY_CHOICE:
            out.append(Problem("question", f"choices[{i}]", f"must be 1-{MAX_CHOICE} printable characters"))
    if user is not None and (not user or len(user) > MAX_USER or not all(c.isalnum() or c in "_.-" for c in user)):
        out.append(Problem("question", "user", f"1-{MAX_USER} letters, digits, '_', '.' or '-'"))
    return out


def check_question(text: str, choices: Sequence[str], user: str | None = None) -> None:
    """Raise a ``ValidationError`` listing ``question_problems``, if any (``ask`` checks before sending)."""
    problems = question_problems(text, choices, user)
    if problems:
        raise ValidationError("question refused", problems)


class _AskEntry(BaseModel):
    """The shape of an entry; the bounds of its values are ``question_problems``'s."""

    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)

    qid: Annotated[StrictStr, Field(pattern=QID_PATTERN)]
    text: StrictStr
    choices: Json[Annotated[list[StrictStr], Field(min_length=2, max_length=MAX_CHOICES)]]
    user: StrictStr | None = None


_REASONS = {  # pydantic's words for the errors an entry can have, in ours
    "list_type": "must be a JSON list of strings", "string_type": "must be a string",
    "json_invalid": "is not valid JSON", "too_short": f"must hold 2 to {MAX_CHOICES} strings",
    "too_long": f"must hold 2 to {MAX_CHOICES} strings", "extra_forbidden": "is not a field of an ask entry",
    "missing": "is missing", "string_pattern_mismatch": "must be 1-64 letters, digits, '_', '.' or '-'",
}


def _entry_problems(exc: PydanticValidationError) -> list[Problem]:
    out = []
    for e in exc.errors():
        loc = [str(p) for p in e["loc"]]
        field = loc[0] + "".join(f"[{p}]" for p in loc[1:]) if loc else "(entry)"
        out.append(Problem(_WHERE, field, _REASONS.get(e["type"], e["msg"])))
    return out


def admit(fields: Mapping[bytes, bytes], seen: Collection[str] = ()) -> QuestionAsked | list[Problem]:
    """The question an ask entry holds, its choices padded to four, or every problem with it; a ``qid``
    in ``seen`` (taken in or answered before) is refused."""
    decoded: dict[str, str] = {}
    problems: list[Problem] = []
    for k, v in fields.items():
        try:
            decoded[k.decode()] = v.decode()
        except UnicodeDecodeError:
            problems.append(Problem(_WHERE, k.decode(errors="replace")[:32], "is not UTF-8"))
    if problems:
        return problems
    try:
        entry = _AskEntry.model_validate(decoded)
    except PydanticValidationError as exc:
        return _entry_problems(exc)
    problems = [Problem(_WHERE, p.field, p.reason) for p in question_problems(entry.text, entry.choices, entry.user)]
    if entry.qid in seen:
        problems.append(Problem(_WHERE, "qid", "already used by another question"))
    if problems:
        return problems
    padded = (*entry.choices, *([DUMMY_CHOICE] * (MAX_CHOICES - len(entry.choices))))
    return QuestionAsked(qid=entry.qid, text=entry.text, choices=padded, user=entry.user)
