"""Implementations and methods by name: the package's own, installed plugins', and dotted paths.

A registry is filled at the edge, never by import side effects (docs/design.md §7): the built-in
implementations are a table of dotted paths (``BUILTIN``), plugins declare theirs as entry points in
their own ``pyproject.toml`` (one group per role, ``coneqsa.pool``, ``coneqsa.stopping``, ..., and
``coneqsa.methods`` for whole methods), and ``use = "package.module:Name"`` names any importable class.
Nothing is imported until it is used. An unknown name is a one-line error listing the known ones; a bad
parameter names the role, the field and the reason, before any episode starts.

An implementation is a class. Its parameters are its ``Params`` attribute (a frozen dataclass or a
pydantic model; none: no parameters), it is made once per episode as ``Class(params)``, or
``Class(params, truth)`` when it declares ``reads_ground_truth = True`` (a bound, never a method: tables
report it apart). What each role's class must provide is its Protocol (``coneqsa.methods`` re-exports
them; docs/extending.md).
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import importlib
import importlib.metadata as md
import inspect
import json
import sys
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import pydantic

from coneqsa.errors import ConEQsAError, ImplementationError, Problem, UnknownNameError
from coneqsa.methods.spec import ROLES, Component, MethodError, MethodSpec, pydantic_problems

__all__ = ["BUILTIN", "ENTRY_POINT_GROUPS", "Implementation", "ImplementationError", "Registry", "ResolvedMethod",
           "load_object"]

#: The package's own implementations, by role and name (imported only when used).
BUILTIN: Final[dict[str, dict[str, str]]] = {
    "parser": {"rules": "coneqsa.modules.parser:RuleParser"},
    "finishing": {"memory": "coneqsa.modules.finishing:ThresholdSettle",
                  "off": "coneqsa.modules.finishing:NoFinishing"},
    "pool": {"priority": "coneqsa.modules.scheduling:PriorityScheduler",
             "fifo": "coneqsa.modules.scheduling:FifoScheduler",
             "oracle": "coneqsa.runtime.oracle:OracleScheduler"},
    "planner": {"frontier": "coneqsa.modules.exploration:Explorer"},
    "stopping": {"confidence": "coneqsa.modules.stopping:ConfidenceStop"},
    "answering": {"best": "coneqsa.modules.answering:BestChoice"},
    "memory": {"group-memory": "coneqsa.modules.group_memory:GroupMemoryModule"},
    "allocation": {"assignment": "coneqsa.modules.allocation:AssignmentAllocation",
                   "nearest": "coneqsa.modules.allocation:NearestAllocation",
                   "independent": "coneqsa.modules.allocation:IndependentAllocation",
                   "oracle": "coneqsa.runtime.oracle_allocation:OracleAllocation"},
}
#: Settings of a role's host module that its section holds beside the implementation's own parameters.
HOSTS: Final[dict[str, str]] = {"planner": "coneqsa.modules.planner:PlannerConfig"}
#: The entry-point group of each role's plugins, and of plugin methods.
ENTRY_POINT_GROUPS: Final[dict[str, str]] = {**{r: f"coneqsa.{r}" for r in ROLES}, "methods": "coneqsa.methods"}
_OWN_ORIGIN = "coneqsa"


class _NoParams(pydantic.BaseModel):
    model_config = pydantic.ConfigDict(frozen=True, extra="forbid")


@functools.cache
def _adapter(params_type: type) -> pydantic.TypeAdapter:
    """The validator of an implementation's ``Params`` (a dataclass or a pydantic model)."""
    return pydantic.TypeAdapter(params_type)


def _param_names(params_type: type) -> frozenset[str]:
    """The parameters ``params_type`` declares (anything else in a method's section is refused)."""
    if isinstance(params_type, type) and issubclass(params_type, pydantic.BaseModel):
        return frozenset(params_type.model_fields)
    return frozenset(f.name for f in dataclasses.fields(params_type))


def load_object(target: str, *, role: str, name: str) -> Any:
    """``package.module:Name`` imported; any failure an ``ImplementationError`` naming the role and name."""
    module, _, attr = target.partition(":")
    if not module or not attr:
        raise ImplementationError(f"{role} implementation {name!r}: {target!r} is not 'package.module:Name'")
    try:
        obj: Any = importlib.import_module(module)
    except Exception as exc:  # an ImportError, or anything the plugin's import raises
        raise ImplementationError(f"{role} implementation {name!r}: cannot import {module!r}: "
                                  f"{type(exc).__name__}: {exc}") from None
    for part in attr.split("."):
        try:
            obj = getattr(obj, part)
        except AttributeError:
            raise ImplementationError(f"{role} implementation {name!r}: module {module!r} has no {attr!r}") from None
    return obj


def _source_digest(obj: Any) -> str:
    """A digest of the code that defines ``obj`` (a plugin's), so a resume never keeps episodes run with
    other code: every source file of its top-level package (a namespace package's folders too), or for a
    top-level module, its file and the modules loaded from beside it (its helpers)."""
    h = hashlib.sha256()
    for f in _code_files(getattr(obj, "__module__", "")):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:12]


def _code_files(module_name: str) -> list[Path]:
    top = sys.modules.get(module_name.partition(".")[0])
    if top is None:
        return []
    folders = [Path(p) for p in getattr(top, "__path__", ())]  # a package (a namespace one has no __file__)
    if folders:
        return sorted({f for d in folders for f in d.rglob("*.py")})
    path = getattr(top, "__file__", None)
    if path is None:
        return []
    here = Path(path).parent
    loaded = {Path(f) for m in list(sys.modules.values()) if (f := getattr(m, "__file__", None))}
    return sorted({Path(path), *(f for f in loaded if f.parent == here and f.suffix == ".py")})


@dataclass(frozen=True)
class Implementation:
    """One role's implementation, loaded: its class, where it comes from and how to check its parameters."""

    role: str
    name: str
    target: str
    origin: str
    obj: Any = field(repr=False, compare=False)

    @property
    def params_type(self) -> type:
        return getattr(self.obj, "Params", None) or _NoParams

    @property
    def reads_ground_truth(self) -> bool:
        return bool(getattr(self.obj, "reads_ground_truth", False))

    @property
    def builtin(self) -> bool:
        return self.origin == _OWN_ORIGIN

    @functools.cached_property
    def identity(self) -> str:
        """What the resume key covers: built-ins are covered by the package's own code version; a
        plugin by its distribution, version and source digest (read once per registry)."""
        return self.target if self.builtin else f"{self.target}@{self.origin}#{_source_digest(self.obj)}"

    def parse(self, params: Mapping[str, Any], where: str) -> Any:
        """The parameters validated (JSON types, no coercion of strings); problems name ``role.field``."""
        unknown = sorted(set(params) - _param_names(self.params_type))
        if unknown:
            known = ", ".join(sorted(_param_names(self.params_type))) or "none"
            raise MethodError("invalid parameters", [Problem(where, f"{self.role}.{k}", f"unknown parameter of "
                                                             f"{self.role} {self.name!r} (its parameters: {known})")
                                                     for k in unknown])
        adapter = _adapter(self.params_type)
        try:
            return adapter.validate_json(json.dumps(dict(params), allow_nan=True), strict=True)
        except pydantic.ValidationError as exc:
            problems = [Problem(p.where, p.field, "unknown parameter") if p.reason.startswith("Unexpected keyword")
                        else p for p in pydantic_problems(where, exc, prefix=self.role)]
            raise MethodError("invalid parameters", problems) from None
        except (ConEQsAError, ValueError, TypeError) as exc:  # the Params' own checks
            raise MethodError("invalid parameters", [Problem(where, self.role, str(exc).replace("\n", " "))]) from None

    def dump(self, params: Any) -> dict[str, Any]:
        return _adapter(self.params_type).dump_python(params, mode="json")

    @property
    def label(self) -> str:
        """How errors name it: its role, its name and where it comes from."""
        return f"{self.role} implementation {self.name!r} ({self.origin})"

    def make(self, params: Any, truth: Any = None) -> Any:
        """A fresh instance for one episode (``truth`` only for an implementation that reads it). A plugin's
        gets its own copy of the parameters (an episode cannot change another's) and comes wrapped so that
        whatever it raises names it (``Guarded``); so does a failure to make it."""
        if self.builtin:
            return self.obj(params, truth) if self.reads_ground_truth else self.obj(params)
        own = copy.deepcopy(params)
        try:
            obj = self.obj(own, truth) if self.reads_ground_truth else self.obj(own)
        except Exception as exc:
            raise ImplementationError(f"{self.label} could not be made: {type(exc).__name__}: {exc}") from exc
        return Guarded(obj, self.label)


class Guarded:
    """A plugin's object: attributes pass through; an exception from a method call becomes an
    ``ImplementationError`` naming the plugin (the episode fails with that name, the others go on)."""

    __slots__ = ("_inner", "_label")

    def __init__(self, inner: Any, label: str) -> None:
        object.__setattr__(self, "_inner", inner)
        object.__setattr__(self, "_label", label)

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._inner, name)
        if not callable(value):
            return value
        label = self._label

        def call(*args: Any, **kwargs: Any) -> Any:
            try:
                return value(*args, **kwargs)
            except Exception as exc:
                raise ImplementationError(f"{label} raised {type(exc).__name__} in {name}(): {exc}") from exc

        return call

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._inner, name, value)

    def __repr__(self) -> str:
        return self._label


@dataclass(frozen=True)
class ResolvedMethod:
    """A method whose every role is loaded and whose parameters are validated; ``spec`` is normalized
    (every parameter written out), so that two specs that configure the same agent compare equal."""

    spec: MethodSpec
    parts: Mapping[str, tuple[Implementation, Any]]
    hosts: Mapping[str, Any] = field(default_factory=dict)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def description(self) -> str:
        return self.spec.description

    @property
    def agent(self):  # AgentSettings
        return self.spec.agent

    @property
    def bound(self) -> bool:
        """Whether it reads ground truth (a role that does, perfect perception, or the world's room priors
        as its commonsense): a bound, not a method."""
        agent = self.spec.agent
        return (agent.perception == "perfect" or agent.commonsense == "world"
                or any(i.reads_ground_truth for i, _ in self.parts.values()))

    def implementation(self, role: str) -> Implementation:
        return self.parts[role][0]

    def params(self, role: str) -> Any:
        return self.parts[role][1]

    def host(self, role: str) -> Any:
        """The settings of ``role``'s host module (``HOSTS``: the Planner's), validated."""
        return self.hosts[role]

    def make(self, role: str, truth: Any = None) -> Any:
        impl, params = self.parts[role]
        return impl.make(params, truth)

    @property
    def finishing(self) -> bool:
        """Whether a Finishing Module answers from memory (not the sequential baselines' ``off``, however
        it is named)."""
        from coneqsa.modules.finishing import NoFinishing

        return not issubclass(self.parts["finishing"][0].obj, NoFinishing)

    def with_perception(self, profile: str) -> ResolvedMethod:
        """This method with the run's profile ``profile`` fixed into it (a method with its own keeps it), so
        that its digest, and a resume, tell runs of different profiles apart."""
        agent = self.spec.agent
        if agent.perception != "run":
            return self
        spec = self.spec.model_copy(update={"agent": agent.model_copy(update={"perception": profile})})
        return ResolvedMethod(spec, self.parts, self.hosts)

    def with_name(self, name: str, description: str | None = None) -> ResolvedMethod:
        return ResolvedMethod(self.spec.renamed(name, description), self.parts, self.hosts)

    def same_agent(self, other: ResolvedMethod) -> bool:
        mine, theirs = self.identities(), other.identities()
        if self.spec.agent.robots == other.spec.agent.robots == 1:  # a single robot never asks its allocation
            mine.pop("allocation", None)
            theirs.pop("allocation", None)
        return self.spec.same_agent(other.spec) and mine == theirs

    @property
    def robots(self) -> int:
        return self.spec.agent.robots

    @property
    def separate_robots(self) -> bool:
        """Whether a team's robots share nothing (the ``independent`` allocation): each runs alone."""
        return self.robots > 1 and bool(getattr(self.parts["allocation"][0].obj, "separate", False))

    def with_robots(self, robots: int) -> ResolvedMethod:
        """This method run by a team of ``robots`` (its allocation and every other part kept); a team this
        method cannot be is a ``MethodError`` naming the field."""
        if robots == self.robots:
            return self
        out = ResolvedMethod(self.spec.with_robots(robots), self.parts, self.hosts)
        problems = _team_problems(out, f"method {self.name}")
        if problems:
            raise MethodError(f"{self.name} cannot run as a team of {robots}", problems)
        return out

    def identities(self) -> dict[str, str]:
        return {r: i.identity for r, (i, _) in self.parts.items()}

    def plugins(self) -> dict[str, str]:
        """The roles played by code from outside the package, with where it comes from."""
        return {r: f"{i.name} ({i.origin})" for r, (i, _) in self.parts.items() if not i.builtin}


def _fit(impl: Implementation) -> None:
    """Refuse, before any episode, what cannot play its role at all: a ``Params`` that is neither a dataclass
    nor a pydantic model, a memory that is not a Group Memory module (the services subscribe by its
    messages), a memory that would read ground truth."""
    params = impl.params_type
    if not (dataclasses.is_dataclass(params) or (isinstance(params, type) and issubclass(params, pydantic.BaseModel))):
        raise ImplementationError(f"{impl.label}: its Params must be a dataclass or a pydantic model, got "
                                  f"{params!r}")
    if impl.role == "memory":
        from coneqsa.modules.group_memory import GroupMemoryModule

        if not issubclass(impl.obj, GroupMemoryModule) or impl.reads_ground_truth:
            raise ImplementationError(f"{impl.label}: a memory must subclass "
                                      "coneqsa.modules.group_memory.GroupMemoryModule and not read ground truth")


def _team_problems(method: ResolvedMethod, where: str) -> list[Problem]:
    """What keeps ``method`` from running as its team: robots that share a memory cannot clear it for each
    question (Explore-EQA's ``shared_memory = false``), unless they share nothing."""
    planner = method.hosts.get("planner")
    if method.robots > 1 and planner is not None and not planner.shared_memory and not method.separate_robots:
        return [Problem(where, "planner.shared_memory", "false clears the one Group Memory a team's robots share; "
                        "run one robot, or allocation 'independent' (robots that share nothing)")]
    return []


@functools.cache
def _host_settings(role: str) -> Implementation | None:
    """The settings type of ``role``'s host module (``HOSTS``), checked like an implementation's
    parameters, or None when the host has none."""
    target = HOSTS.get(role)
    if target is None:
        return None
    settings = load_object(target, role=role, name="host")
    return Implementation(role, "host", target, _OWN_ORIGIN, type(settings.__name__, (), {"Params": settings}))


def _fields(impl: Implementation) -> frozenset[str]:
    return _param_names(impl.params_type)


def _installed_entry_points(group: str) -> tuple[md.EntryPoint, ...]:
    return tuple(md.entry_points(group=group))


def _dist_origin(ep: md.EntryPoint) -> str:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "plugin"
    return f"{dist.metadata['Name']} {dist.version}"


class Registry:
    """Where names are looked up: the built-ins, the entry points of installed plugins, dotted paths.

    ``entry_points`` (group name -> entry points) is read once per registry; tests pass their own."""

    def __init__(self, builtin: Mapping[str, Mapping[str, str]] = BUILTIN,
                 entry_points: Callable[[str], Iterable[md.EntryPoint]] = _installed_entry_points,
                 builtin_methods: Callable[[], Mapping[str, MethodSpec]] | None = None) -> None:
        self._builtin = builtin
        self._eps: dict[str, dict[str, md.EntryPoint]] = {
            role: {ep.name: ep for ep in entry_points(group)} for role, group in ENTRY_POINT_GROUPS.items()}
        self._builtin_methods = builtin_methods
        self._loaded: dict[tuple[str, str], Implementation] = {}
        self._methods: dict[str, MethodSpec] | None = None

    @classmethod
    @functools.cache
    def installed(cls) -> Registry:
        """The registry of this process: the package and the plugins installed in its environment."""
        from coneqsa.methods.builtin import known_methods

        return cls(builtin_methods=known_methods)

    # ------------------------------------------------------------------------ implementations
    def names(self, role: str) -> tuple[str, ...]:
        """Every name ``role`` knows: the built-ins first, then the plugins'."""
        return (*self._builtin[role], *(n for n in sorted(self._eps[role]) if n not in self._builtin[role]))

    def implementation(self, role: str, use: str) -> Implementation:
        """The implementation ``use`` names for ``role``; an unknown name lists the known ones."""
        if role not in self._builtin:
            raise UnknownNameError("module role", role, self._builtin)
        key = (role, use)
        hit = self._loaded.get(key)
        if hit is not None:
            return hit
        if use in self._builtin[role]:
            target, origin = self._builtin[role][use], _OWN_ORIGIN
        elif use in self._eps[role]:
            ep = self._eps[role][use]
            target, origin = ep.value, _dist_origin(ep)
        elif ":" in use:
            target, origin = use, "dotted path"
        else:
            raise UnknownNameError(f"{role} implementation", use, self.names(role))
        obj = load_object(target, role=role, name=use)
        if not inspect.isclass(obj):
            raise ImplementationError(f"{role} implementation {use!r}: {target!r} is not a class")
        impl = self._loaded[key] = Implementation(role, use, target, origin, obj)
        return impl

    def resolve(self, spec: MethodSpec, where: str | None = None) -> ResolvedMethod:
        """Every role of ``spec`` loaded and its parameters checked; all problems at once."""
        where = where or f"method {spec.name}"
        parts: dict[str, tuple[Implementation, Any]] = {}
        hosts: dict[str, Any] = {}
        normal: dict[str, Component] = {}
        problems: list[Problem] = []
        for role in ROLES:
            comp = spec.component(role)
            params = comp.params()
            host = _host_settings(role)
            try:
                if host is not None:
                    mine = {k: params.pop(k) for k in list(params) if k in _fields(host)}
                    hosts[role] = host.parse(mine, where)
                impl = self.implementation(role, comp.use)
                _fit(impl)
                parts[role] = (impl, impl.parse(params, where))
                written = {**(host.dump(hosts[role]) if host is not None else {}), **impl.dump(parts[role][1])}
                normal[role] = Component(use=comp.use, **written)
            except UnknownNameError as exc:
                problems.append(Problem(where, f"{role}.use", f"{exc} (or a class by its dotted path, "
                                                              "package.module:Name)"))
            except ImplementationError as exc:
                problems.append(Problem(where, f"{role}.use", str(exc)))
            except MethodError as exc:
                problems.extend(exc.problems)
        if not problems:
            resolved = ResolvedMethod(spec.model_copy(update=normal), parts, hosts)
            problems = _team_problems(resolved, where)
        if problems:
            raise MethodError(f"invalid method {spec.name}", problems)
        return resolved

    # ----------------------------------------------------------------------------------- methods
    def methods(self) -> dict[str, MethodSpec]:
        """Every method by name: the built-in ones, then the plugins' (``coneqsa.methods`` entry points:
        each a ``MethodSpec``, a list of them, or a function returning either)."""
        if self._methods is None:
            out = dict(self._builtin_methods() if self._builtin_methods else {})
            for ep_name, ep in sorted(self._eps["methods"].items()):
                for spec in _plugin_methods(ep, ep_name):
                    if spec.name in out:
                        raise MethodError("duplicate method", [Problem(
                            f"entry point {ep_name} ({_dist_origin(ep)})", "name",
                            f"{spec.name!r} is already a method; rename it")])
                    out[spec.name] = spec
            self._methods = out
        return self._methods

    def method(self, name: str) -> MethodSpec:
        try:
            return self.methods()[name]
        except KeyError:
            raise UnknownNameError("method", name, self.methods()) from None

    def origin_of(self, name: str) -> str:
        """Where method ``name`` comes from: "built-in", or the plugin's distribution and version."""
        if self._builtin_methods is not None and name in self._builtin_methods():
            return "built-in"
        for ep_name, ep in self._eps["methods"].items():
            if any(s.name == name for s in _plugin_methods(ep, ep_name)):
                return _dist_origin(ep)
        return "file"


def _plugin_methods(ep: md.EntryPoint, ep_name: str) -> list[MethodSpec]:
    where = f"entry point {ep_name} ({_dist_origin(ep)})"
    try:
        obj = ep.load()
    except Exception as exc:
        raise ImplementationError(f"method {where}: cannot load {ep.value!r}: {type(exc).__name__}: {exc}") from None
    if callable(obj) and not isinstance(obj, MethodSpec):
        obj = obj()
    items = obj if isinstance(obj, list | tuple) else [obj]
    out = []
    for item in items:
        if isinstance(item, MethodSpec):
            out.append(item)
        elif isinstance(item, dict):
            out.append(MethodSpec.from_mapping(item, where))
        else:
            raise MethodError("invalid plugin method", [Problem(where, "method", f"got {type(item).__name__}, "
                                                               "expected a MethodSpec")])
    return out
