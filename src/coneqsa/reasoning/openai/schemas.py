"""What each role asks a model for: its prompt (package data, versioned), the strict JSON schema of the
reply sent as ``response_format``, and the pydantic model that validates the reply on our side.

Validation is ours, not the server's: a server may ignore the schema, so every reply is parsed with
pydantic and checked against the request (one answer per question in order, a letter among the
question's options, confidences and relevances in [0, 1]). A failure is a ``ModelReplyError`` whose
``fault`` says which rule broke: "malformed" (not JSON), "off-schema", "invalid-option".
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from functools import cache
from importlib import resources
from typing import Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field
from pydantic import ValidationError as PydanticValidationError

from coneqsa.reasoning.openai.errors import ModelReplyError
from coneqsa.reasoning.parsing import KINDS

__all__ = ["COMBINED_PARTS", "ROLE_SCHEMAS", "AdviseReply", "AssessReply", "CaptionReply", "DependenciesReply",
           "ParseReply", "Prompt", "UrgencyReply", "load_json", "load_prompt", "parse_reply", "parse_value"]

M = TypeVar("M", bound=BaseModel)
_STRICT = ConfigDict(extra="forbid", frozen=True)


class AnswerItem(BaseModel):
    model_config = _STRICT
    qid: str
    letter: Literal["A", "B", "C", "D"]
    confidence: float = Field(ge=0.0, le=1.0)
    reason: str


class AssessReply(BaseModel):
    model_config = _STRICT
    answers: list[AnswerItem]


class AdviseReply(BaseModel):
    model_config = _STRICT
    relevance: list[float]
    visit_room: bool


class ParseReply(BaseModel):
    model_config = _STRICT
    kind: Literal["existence", "counting", "state", "color", "location", "relation"]
    targets: list[str]
    object: str | None
    room: str | None
    room_type: str | None
    landmark: str | None
    attribute: str | None
    relation: str | None
    scope: Literal["local", "global"]
    asks: Literal["subject", "reference"] | None
    grounded: bool
    unknown: str | None
    negated: bool


class UrgencyReply(BaseModel):
    model_config = _STRICT
    urgency: float = Field(ge=0.0, le=1.0)


class DependenciesReply(BaseModel):
    model_config = _STRICT
    depends_on: list[str]


class ObjectAttributes(BaseModel):
    model_config = _STRICT
    color: str | None
    state: str | None


class CaptionReply(BaseModel):
    model_config = _STRICT
    room: str = Field(min_length=1)
    caption: str = Field(min_length=1)
    attributes: list[ObjectAttributes]


def _obj(props: dict[str, dict]) -> dict:
    return {"type": "object", "properties": props, "required": list(props), "additionalProperties": False}


_NSTR = {"type": ["string", "null"]}
_ASSESS = _obj({"answers": {"type": "array", "items": _obj({
    "qid": {"type": "string"}, "letter": {"type": "string", "enum": ["A", "B", "C", "D"]},
    "confidence": {"type": "number"}, "reason": {"type": "string"}})}})

_PARSE = _obj({
    "kind": {"type": "string", "enum": list(KINDS)}, "targets": {"type": "array", "items": {"type": "string"}},
    "object": _NSTR, "room": _NSTR, "room_type": _NSTR, "landmark": _NSTR, "attribute": _NSTR,
    "relation": _NSTR, "scope": {"type": "string", "enum": ["local", "global"]},
    "asks": {"type": ["string", "null"], "enum": ["subject", "reference", None]},
    "grounded": {"type": "boolean"}, "unknown": _NSTR, "negated": {"type": "boolean"}})
_URGENCY = _obj({"urgency": {"type": "number"}})
_DEPENDENCIES = _obj({"depends_on": {"type": "array", "items": {"type": "string"}}})

#: The roles a combined request answers at once, each reply part under its role's name.
COMBINED_PARTS: dict[str, tuple[str, ...]] = {
    "understand": ("parse", "urgency", "dependencies"),
    "stop_recheck": ("stopping", "finishing"),
}

#: The strict JSON schema of each role's reply, and its name in ``response_format``.
ROLE_SCHEMAS: dict[str, tuple[str, dict, type[BaseModel]]] = {
    "finishing": ("assessments", _ASSESS, AssessReply),
    "stopping": ("assessments", _ASSESS, AssessReply),
    "answering": ("assessments", _ASSESS, AssessReply),
    "frontier_relevance": ("frontier_relevance", _obj({
        "relevance": {"type": "array", "items": {"type": "number"}}, "visit_room": {"type": "boolean"}}),
        AdviseReply),
    "parse": ("parsed_question", _PARSE, ParseReply),
    "urgency": ("urgency", _URGENCY, UrgencyReply),
    "dependencies": ("dependencies", _DEPENDENCIES, DependenciesReply),
    # combined requests: the reply parts are validated one by one (``reasoner.py``), so no one model here
    "understand": ("question_understanding", _obj({"parse": _PARSE, "urgency": _URGENCY,
                                                   "dependencies": _DEPENDENCIES}), BaseModel),
    "stop_recheck": ("step_assessments", _obj({"stopping": _ASSESS, "finishing": _ASSESS}), BaseModel),
    "captions": ("view_description", _obj({
        "room": {"type": "string"}, "caption": {"type": "string"},
        "attributes": {"type": "array", "items": _obj({"color": _NSTR, "state": _NSTR})}}), CaptionReply),
}


@dataclass(frozen=True, slots=True)
class Prompt:
    role: str
    version: int
    system: str


@cache
def load_prompt(role: str) -> Prompt:
    """The role's prompt file ``prompts/<role>.md``: a ``version: N`` line, ``---``, the system prompt."""
    text = resources.files("coneqsa.reasoning.openai").joinpath("prompts", f"{role}.md").read_text()
    head, _, body = text.partition("\n---\n")
    key, _, value = head.partition(":")
    if key.strip() != "version" or not value.strip().isdigit() or not body.strip():
        raise ValueError(f"prompt file for role {role!r} must start with 'version: N' and '---'")
    return Prompt(role, int(value), body.strip())


def load_json(text: str) -> object:
    """The reply text as JSON data; ``ModelReplyError`` ("malformed") otherwise."""
    try:
        return json.loads(text)
    except (json.JSONDecodeError, TypeError):
        raise ModelReplyError(f"the reply is not JSON: {text[:60]!r}", "malformed") from None


def parse_reply(text: str, model: type[M]) -> M:
    """The reply text as ``model``; ``ModelReplyError`` ("malformed" or "off-schema") otherwise."""
    return parse_value(load_json(text), model)


def parse_value(data: object, model: type[M]) -> M:
    """JSON data (a reply, or one part of a combined reply) as ``model``; ``ModelReplyError`` ("off-schema")."""
    try:
        return model.model_validate(data)
    except PydanticValidationError as exc:
        first = exc.errors()[0]
        where = ".".join(str(x) for x in first["loc"]) or "(reply)"
        raise ModelReplyError(f"the reply breaks the schema at {where}: {first['msg']}", "off-schema") from None
