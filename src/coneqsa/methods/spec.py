"""A method as one value: which implementation plays each module role, with its parameters (docs/design.md §7).

A ``MethodSpec`` is plain data (names and numbers): it reads from and writes to a TOML file, travels on
the wire to Redis services and workers, and is what a bench's resume key digests. Nothing here imports
an implementation (only the body's defaults, and the curves' own check for ``[agent.recalibration]``);
``methods/registry.py`` resolves the names and validates the parameters. A method
file looks like::

    name = "my-method"
    description = "coneqsa, stopping on a margin"

    [agent]
    perception = "run"        # the run's profile, or realistic | clean | perfect | none

    [pool]
    use = "priority"          # a built-in name, a plugin's, or package.module:Name
    w_u = 1.0

    [stopping]
    use = "margin"
    margin = 0.3

A role left out keeps its built-in default (``DEFAULTS``); a parameter left out keeps the
implementation's own default.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, Final, Literal

import pydantic
from pydantic import BaseModel, ConfigDict, Field

from coneqsa.dataset.schema import MAX_ROBOTS
from coneqsa.errors import Problem, ValidationError
from coneqsa.modules.body import BodyConfig
from coneqsa.reasoning.recalibration import Recalibration

__all__ = ["DEFAULTS", "MAX_ROBOTS", "NAME_PATTERN", "ROLES", "AgentSettings", "Component", "MethodError", "MethodSpec",
           "pydantic_problems"]

#: The module roles a method fills, in the order a method file lists them (``allocation``, hosted by the
#: Planner, matters only to a team of several robots).
ROLES: Final[tuple[str, ...]] = ("parser", "finishing", "pool", "planner", "stopping", "answering", "memory",
                                 "allocation")
#: The implementation of each role when a method file leaves it out.
DEFAULTS: Final[dict[str, str]] = {"parser": "rules", "finishing": "memory", "pool": "priority",
                                   "planner": "frontier", "stopping": "confidence", "answering": "best",
                                   "memory": "group-memory", "allocation": "assignment"}

#: A method name: it labels logs, episode ids (``<scenario>/<method>``) and file names.
NAME_PATTERN: Final[str] = r"^[A-Za-z0-9][A-Za-z0-9._+-]{0,63}$"

Perception = Literal["run", "realistic", "clean", "perfect", "none"]


class MethodError(ValidationError):
    """A method (a file, a plugin's, or one built in code) is invalid; one line per problem, each naming
    where it is (the file), the field and the reason."""

    def __init__(self, message: str, problems: list[Problem] | tuple[Problem, ...] = ()) -> None:
        super().__init__(message, problems)
        self.args = ("\n".join(f"error: {p}" for p in self.problems) if self.problems else message,)

    def __str__(self) -> str:
        return str(self.args[0])


def _finite_positive(x: float) -> float:
    if not (math.isfinite(x) and x > 0):
        raise ValueError("must be a finite number > 0")
    return x


class Component(BaseModel):
    """One module role: ``use`` names its implementation; every other key is one of its parameters."""

    model_config = ConfigDict(frozen=True, extra="allow")

    use: str = Field(min_length=1, max_length=200)

    def params(self) -> dict[str, Any]:
        """The parameters as written (not yet validated by the implementation)."""
        return dict(self.model_extra or {})


class AgentSettings(BaseModel):
    """What every module of the agent shares: the perception profile (``run``: the run's, set by
    ``--perception``; ``none``: an annotator that sees nothing), whether the reasoner knows where things
    usually are (``commonsense``: true, its own shipped belief; false, nothing; ``"world"``, the world's
    catalog priors, which makes the method a bound), whether its confidences go through the curves fitted
    on validation episodes for that perception and commonsense (``recalibration``: true, the shipped curves
    of the setting, which keeps its posteriors where none were fitted; false, none; or a table of the
    method's own curves by question kind, ``{kind = {slope, intercept, n}}``, as
    ``scripts/fit_recalibration.py --method`` writes them; ``reasoning/recalibration.py``), the body's step
    (clock cost and reach), and how many robots the team has (``robots``, 1 to ``MAX_ROBOTS``;
    ``--agents`` sets it for a run)."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    perception: Perception = "run"
    commonsense: bool | Literal["world"] = True
    recalibration: bool | dict[str, dict[str, float | int]] = True
    step_seconds: float = BodyConfig().step_seconds
    max_step_m: float = BodyConfig().max_step_m
    robots: int = 1

    @pydantic.field_validator("step_seconds", "max_step_m")
    @classmethod
    def _positive(cls, v: float) -> float:
        return _finite_positive(v)

    @pydantic.field_validator("recalibration", mode="plain")
    @classmethod
    def _curves(cls, v: Any) -> bool | dict[str, dict[str, float | int]]:
        if isinstance(v, bool):
            return v
        if not isinstance(v, dict):
            raise ValueError("must be true, false or a table of curves by question kind")
        try:
            curves = Recalibration.from_table(v, "recalibration")
        except ValidationError as exc:
            raise ValueError("; ".join(f"{p.field}: {p.reason}" for p in exc.problems)) from None
        return {kind: {"slope": c.slope, "intercept": c.intercept, "n": c.n} for kind, c in sorted(curves.maps.items())}

    @pydantic.field_validator("robots")
    @classmethod
    def _team(cls, v: int) -> int:
        if not 1 <= v <= MAX_ROBOTS:
            raise ValueError(f"must be 1 to {MAX_ROBOTS} robots")
        return v

    def perception_profile(self, run_profile: str) -> str:
        """The annotator profile this method runs with when the run asks for ``run_profile``."""
        return run_profile if self.perception == "run" else self.perception


def _default(role: str) -> Component:
    return Component(use=DEFAULTS[role])


class MethodSpec(BaseModel):
    """A method: its name and description, the agent settings and one ``Component`` per role."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    name: str = Field(pattern=NAME_PATTERN)
    description: str = Field(default="", max_length=500)
    agent: AgentSettings = AgentSettings()
    parser: Component = Field(default_factory=lambda: _default("parser"))
    finishing: Component = Field(default_factory=lambda: _default("finishing"))
    pool: Component = Field(default_factory=lambda: _default("pool"))
    planner: Component = Field(default_factory=lambda: _default("planner"))
    stopping: Component = Field(default_factory=lambda: _default("stopping"))
    answering: Component = Field(default_factory=lambda: _default("answering"))
    memory: Component = Field(default_factory=lambda: _default("memory"))
    allocation: Component = Field(default_factory=lambda: _default("allocation"))

    def component(self, role: str) -> Component:
        return getattr(self, role)

    def with_component(self, role: str, use: str | None = None, **params: Any) -> MethodSpec:
        """This spec with ``role``'s implementation replaced (``use``) and/or parameters set."""
        old = self.component(role)
        keep = {} if use is not None and use != old.use else old.params()
        return self.model_copy(update={role: Component(use=use or old.use, **{**keep, **params})})

    def renamed(self, name: str, description: str | None = None) -> MethodSpec:
        return MethodSpec.model_validate({**self.model_dump(), "name": name,
                                          "description": self.description if description is None else description})

    def same_agent(self, other: MethodSpec) -> bool:
        """Whether the two configure the same agent: only their name and description differ, or, for a
        single robot, their allocation too, which it never asks (compare normalized specs,
        ``ResolvedMethod.spec``, so that a default written out equals one left out)."""
        skip = {"name", "description"} | ({"allocation"} if self.agent.robots == other.agent.robots == 1 else set())
        return self.model_dump(exclude=skip) == other.model_dump(exclude=skip)

    def with_robots(self, robots: int) -> MethodSpec:
        """This method run by a team of ``robots`` (1: a single agent); out of range, a ``MethodError``."""
        try:
            agent = AgentSettings.model_validate({**self.agent.model_dump(), "robots": robots})
        except pydantic.ValidationError as exc:
            raise MethodError("invalid team", pydantic_problems(f"method {self.name}", exc, prefix="agent")) from None
        return self.model_copy(update={"agent": agent})

    # ------------------------------------------------------------------------------------ files
    def to_toml(self) -> str:
        """The spec as a method file a user can copy and edit (every role, every parameter)."""
        import tomli_w

        body = self.model_dump(mode="json")
        return tomli_w.dumps(body)

    @classmethod
    def from_mapping(cls, body: Any, where: str) -> MethodSpec:
        """A spec from parsed TOML or JSON; every problem names ``where`` (a file), the field and the reason."""
        if not isinstance(body, dict):
            raise MethodError("invalid method", [Problem(where, "method", "must be a table")])
        try:
            return cls.model_validate(body)
        except pydantic.ValidationError as exc:
            raise MethodError("invalid method", pydantic_problems(where, exc)) from None

    @classmethod
    def from_toml(cls, text: str, where: str) -> MethodSpec:
        try:
            body = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise MethodError("invalid method file", [Problem(where, "TOML", str(exc))]) from None
        return cls.from_mapping(body, where)

    @classmethod
    def read(cls, path: str | Path) -> MethodSpec:
        """A method file; an unreadable file or bad TOML is a ``MethodError`` naming the file."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise MethodError("unreadable method file", [Problem(str(p), "file", reason)]) from None
        return cls.from_toml(text, str(p))


def pydantic_problems(where: str, exc: pydantic.ValidationError, prefix: str = "") -> list[Problem]:
    """A pydantic error as our problems: the dotted field (under ``prefix``) and a reason a user can act on."""
    out = []
    for err in exc.errors():
        loc = [str(x) for x in err["loc"] if str(x) not in ("function-after", "function-before")]
        field = ".".join(p for p in (prefix, *loc) if p) or prefix or "method"
        kind = err["type"]
        if kind == "extra_forbidden":
            reason = "unknown field"
        elif kind == "missing":
            reason = "required"
        elif kind == "literal_error":
            reason = f"{err['input']!r} is not one of {err.get('ctx', {}).get('expected', '?')}"
        elif kind == "string_pattern_mismatch" and loc[-1:] == ["name"]:
            reason = f"{err['input']!r}: 1-64 letters, digits, '.', '_', '+' or '-', starting with a letter or digit"
        else:
            reason = err["msg"].removeprefix("Value error, ")
            if "input" in err and kind not in ("missing",):
                reason = f"{reason} (got {err['input']!r})"
        out.append(Problem(where, field, reason))
    return out
