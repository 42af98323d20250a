"""The CAEQs data format, version 1 (docs/design.md §4): dataset, scenario and question models.

``urgency`` and ``answer`` are annotations for the evaluator; the agent never reads them. ``meta`` is
free-form generator output (what a question is about, in scene terms) with the same restriction.
Every number is finite and inside the bounds below, so that no value a file can hold (``Infinity``,
``1e308``, ``NaN``) reaches the scoring or the navigation grid.
"""

from __future__ import annotations

import math
from typing import Any, Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, SerializerFunctionWrapHandler, field_validator, model_serializer
from pydantic_core import PydanticCustomError

from coneqsa.sim.spec import SceneSpec

__all__ = [
    "DATASET_FORMAT",
    "DUMMY_CHOICE",
    "LETTERS",
    "MAX_ARRIVAL_S",
    "MAX_COORDINATE_M",
    "MAX_META_DEPTH",
    "MAX_ROBOTS",
    "MAX_STEPS",
    "QUESTION_CATEGORIES",
    "Dataset",
    "HabitatScene",
    "InitPose",
    "Question",
    "QuestionCategory",
    "Scenario",
]

DATASET_FORMAT = "caeqs"
LETTERS: tuple[str, ...] = ("A", "B", "C", "D")
DUMMY_CHOICE = "(Do not choose this option)"
#: The five question categories of CAEQs (not ``catalog.CATEGORIES``, which are object categories).
QuestionCategory = Literal["existence", "counting", "state", "location", "relation"]
QUESTION_CATEGORIES: tuple[str, ...] = get_args(QuestionCategory)
#: A question arrives within a day of the episode's start (the generator's come by 240 s).
MAX_ARRIVAL_S = 86_400.0
#: Start poses lie within 10 km of the origin (a house spans metres; HM3D's tens of metres).
MAX_COORDINATE_M = 10_000.0
#: A step budget above this is a typo, not a budget (generated ones are 20 to 60 steps).
MAX_STEPS = 100_000
#: ``meta`` nests at most this deep (the generator's is 2 deep): deeper data would outrun the readers' stacks.
MAX_META_DEPTH = 16


class _Frozen(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Question(_Frozen):
    """One multiple-choice question; ``category_inferred`` marks a category guessed by the Parser (an
    imported benchmark without category labels), not annotated."""

    id: str = Field(min_length=1)
    text: str = Field(min_length=1)
    choices: tuple[str, ...] = Field(min_length=4, max_length=4)
    answer: Literal["A", "B", "C", "D"]
    urgency: float = Field(ge=0.0, le=1.0)
    arrival_s: float = Field(ge=0.0, le=MAX_ARRIVAL_S)
    category: QuestionCategory
    category_inferred: bool = False
    meta: dict[str, Any] = Field(default_factory=dict)

    @field_validator("meta")
    @classmethod
    def _plain_meta(cls, meta: dict[str, Any]) -> dict[str, Any]:
        problem = _meta_problem(meta)
        if problem is not None:
            raise PydanticCustomError("meta_value", "{path}: {reason}", {"path": problem[0], "reason": problem[1]})
        return meta

    @model_serializer(mode="wrap")
    def _omit_default_marker(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        # Written only when set, so that datasets without inferred categories keep their exact bytes.
        return _without(handler(self), "category_inferred", False)

    @property
    def answer_text(self) -> str:
        return self.choices[LETTERS.index(self.answer)]


#: The most robots a team may have (``--agents``, a scenario's ``init_poses``): each is a body, an
#: environment state and a step loop; 8 keeps a 40-scene bench of a team within minutes.
MAX_ROBOTS = 8


class InitPose(_Frozen):
    """The start pose on the floor plane; ``height`` is the up coordinate where a backend has one
    (Habitat's y), omitted for the built-in simulator."""

    x: float = Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M)
    y: float = Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M)
    yaw: float = 0.0
    height: float | None = Field(default=None, ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M)

    @model_serializer(mode="wrap")
    def _omit_no_height(self, handler: SerializerFunctionWrapHandler) -> dict[str, Any]:
        return _without(handler(self), "height", None)


def _meta_problem(meta: Any) -> tuple[str, str] | None:
    """(where, why) ``meta`` cannot be kept, e.g. ``("meta.a.b", "nested more than 16 levels deep")``
    (too deep, or a number that is not finite); None when it is plain JSON data."""
    stack: list[tuple[Any, str, int]] = [(meta, "meta", 1)]
    while stack:
        value, path, depth = stack.pop()
        if isinstance(value, float) and not math.isfinite(value):
            return path, f"must be a finite number, got {value}"
        if isinstance(value, dict | list):
            if depth > MAX_META_DEPTH:
                return path, f"nested more than {MAX_META_DEPTH} levels deep"
            items = value.items() if isinstance(value, dict) else enumerate(value)
            stack.extend((v, f"{path}.{k}" if isinstance(value, dict) else f"{path}[{k}]", depth + 1)
                         for k, v in items)
    return None


def _without(data: dict[str, Any], key: str, default: object) -> dict[str, Any]:
    """``data`` less ``key`` when it holds its default (an optional field left unset is not written)."""
    if key in data and data[key] == default:
        del data[key]
    return data


class HabitatScene(_Frozen):
    """An HM3D scene for the Habitat backend: scene id (e.g. ``00853-5cdEh9F2hJL``) and floor index."""

    hm3d: str = Field(min_length=1)
    floor: int = 0


class Scenario(_Frozen):
    """One EQsA scenario: a scene (inline spec, a path to one, or an HM3D reference), budget, pose, questions.
    ``init_poses``: the start poses of a team's robots, in order (a team of N takes the first N; without
    them a single agent starts at ``init_pose`` and a team's other robots where the seed puts them); left
    out of the file when absent."""

    id: str = Field(min_length=1)
    scene: SceneSpec | HabitatScene | str
    max_steps: int = Field(gt=0, le=MAX_STEPS)
    init_pose: InitPose
    questions: tuple[Question, ...] = Field(min_length=1)
    init_poses: tuple[InitPose, ...] | None = Field(default=None, min_length=1, max_length=MAX_ROBOTS,
                                                    exclude_if=lambda v: v is None)


class Dataset(_Frozen):
    format: Literal["caeqs"] = DATASET_FORMAT
    version: Literal[1] = 1
    name: str = Field(min_length=1)
    split: str = Field(min_length=1)
    scenarios: tuple[Scenario, ...] = ()
