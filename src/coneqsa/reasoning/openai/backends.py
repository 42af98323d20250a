"""The reasoning roles of ``coneqsa.toml`` built for one process: which role runs on which model.

``ModelBackends`` holds one ``ChatClient`` per distinct endpoint and the reply cache, and builds, per
episode and module, the reasoner (or parser, urgency estimator, dependency inferer, captioner) of each role:
the OpenAI-compatible one when the role's backend is ``openai``, else None (the caller keeps its
symbolic default, exactly as without a config). Roles on one endpoint and model share requests
(``schemas.COMBINED_PARTS``): parse, urgency and dependencies go in one ``understand`` request, and
the Stopping Module's reasoner also carries the finishing role's re-check (``stop_recheck``); roles on
different models keep their own requests. ``CallLogged`` wraps a module so that the
``ModelCall`` records its reasoners left during a handler are emitted, before the handler's own
messages, into the episode log.
"""

from __future__ import annotations

import time
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import pydantic

from coneqsa.config.models import ConeqsaConfig, RoleSettings
from coneqsa.errors import Problem, ValidationError
from coneqsa.perception.yolo import Captioner
from coneqsa.protocol.blobs import BlobStore
from coneqsa.protocol.envelope import Message
from coneqsa.protocol.messages import ModelCall
from coneqsa.reasoning.openai.breaker import CircuitBreaker
from coneqsa.reasoning.openai.cache import ReplyCache
from coneqsa.reasoning.openai.caller import CallSink, RoleCaller
from coneqsa.reasoning.openai.client import ChatClient, Endpoint
from coneqsa.reasoning.openai.reasoner import OpenAIDependencies, OpenAIParser, OpenAIReasoner, OpenAIUrgency
from coneqsa.reasoning.openai.schemas import COMBINED_PARTS
from coneqsa.reasoning.port import DependencyInferer, QuestionParser, Reasoner
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.reasoning.urgency import UrgencyEstimator

__all__ = ["REASONING_ROLES", "CallLogged", "ModelBackends", "read_config"]

#: The reasoning roles this backend serves; it also serves ``captions``, the perception role.
REASONING_ROLES = ("parse", "urgency", "dependencies", "finishing", "stopping", "answering", "frontier_relevance")
_MODEL_ROLES = (*REASONING_ROLES, "captions")


def _endpoint(r: RoleSettings) -> Endpoint:
    return Endpoint(base_url=r.base_url or "", model=r.model or "", api_key_env=r.api_key_env,
                    temperature=r.temperature, timeout_s=r.timeout_s, max_retries=r.max_retries,
                    concurrency=r.concurrency, max_retry_after_s=r.max_retry_after_s)


class ModelBackends:
    """See the module docstring. ``sleep`` is the wait between retries (tests pass a no-op); ``clock``
    times the circuit breakers' cool-downs (one breaker per server ``base_url``)."""

    def __init__(self, config: ConeqsaConfig, *, sleep: Callable[[float], None] = time.sleep,
                 environ: Mapping[str, str] | None = None, seed: int = 0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config
        self.cache = ReplyCache(config.cache.dir, config.cache.mode)
        self._sleep, self._seed = sleep, seed
        self._clients: dict[Endpoint, ChatClient] = {}
        cb = config.circuit_breaker
        self.breakers: dict[str, CircuitBreaker] = {}
        for role in _MODEL_ROLES:
            r = config.role(role)
            if r.backend == "openai":
                ep = _endpoint(r)
                if ep not in self._clients:
                    breaker = self.breakers.setdefault(ep.base_url, CircuitBreaker(
                        cb.failures, cb.cooldown_s, enabled=cb.enabled, clock=clock))
                    self._clients[ep] = ChatClient(ep, environ=environ, breaker=breaker)

    @property
    def active(self) -> bool:
        """True when at least one reasoning role runs on a model."""
        return any(self.uses_model(r) for r in REASONING_ROLES)

    def uses_model(self, role: str) -> bool:
        return self.config.role(role).backend == "openai"

    def _caller(self, role: str, client_of: str | None = None) -> RoleCaller:
        """The caller of ``role`` (a role or a combined role) on the endpoint of ``client_of`` (default: its own)."""
        return RoleCaller(role, self._clients[_endpoint(self.config.role(client_of or role))], self.cache,
                          sleep=self._sleep, seed=self._seed)

    def shared(self, *roles: str) -> bool:
        """True when every one of ``roles`` runs on a model, all on one endpoint and model (one request may
        serve them all)."""
        if not all(self.uses_model(r) for r in roles):
            return False
        return len({_endpoint(self.config.role(r)) for r in roles}) == 1

    def reasoner(self, role: str, sink: CallSink, blobs: BlobStore | None = None,
                 fallback: SymbolicReasoner | None = None) -> Reasoner | None:
        """The role's model reasoner (None when the role is symbolic); ``fallback`` answers failed calls."""
        if not self.uses_model(role):
            return None
        recheck = self._caller("stop_recheck", "stopping") if role == "stopping" and self.shared(
            *COMBINED_PARTS["stop_recheck"]) else None
        return OpenAIReasoner(self._caller(role), sink, blobs=blobs, fallback=fallback, recheck=recheck)

    def urgency(self, sink: CallSink, fallback: UrgencyEstimator) -> UrgencyEstimator:
        return OpenAIUrgency(self._caller("urgency"), sink, fallback) if self.uses_model("urgency") else fallback

    def parser(self, sink: CallSink, symbolic: QuestionParser, urgency: UrgencyEstimator) -> QuestionParser | None:
        """The parse role's parser (None: keep the symbolic one); urgency always from ``urgency``;
        ``symbolic`` (whose own urgency is then replaced) answers a call that falls back. When parse,
        urgency and dependencies share one model, its ``understand`` asks all three in one request."""
        if not self.uses_model("parse"):
            return None
        combined = self._caller("understand", "parse") if self.shared(*COMBINED_PARTS["understand"]) else None
        return OpenAIParser(self._caller("parse"), sink, urgency, symbolic, combined)

    @staticmethod
    def logged(make: Callable[[CallSink], Any], counter: Any) -> CallLogged:
        """``make(sink)`` builds a module whose model-backed roles record into ``sink``; the module comes
        back wrapped so that those records reach the episode log (requests counted into ``counter``)."""
        sink = CallSink(counter=counter)
        return CallLogged(make(sink), sink)

    def dependencies(self, sink: CallSink) -> DependencyInferer | None:
        return OpenAIDependencies(self._caller("dependencies"), sink) if self.uses_model("dependencies") else None

    def captioner(self, sink: CallSink, fallback: Captioner | None = None) -> Captioner | None:
        """The captions role's captioner for a ``YoloAnnotator`` (None when the role is symbolic);
        ``fallback`` (default ``LabelCaptioner``) describes the views whose call fails."""
        if not self.uses_model("captions"):
            return None
        from coneqsa.reasoning.openai.captioner import OpenAICaptioner

        return OpenAICaptioner(self._caller("captions"), sink, fallback)


class CallLogged:
    """A module whose handlers also emit the ``ModelCall`` records its model-backed roles left behind."""

    def __init__(self, module: Any, sink: CallSink) -> None:
        self.inner, self.sink = module, sink
        self.name, self.subscribes = module.name, module.subscribes

    def handle(self, msg: Message) -> list[Message]:
        out = self.inner.handle(msg)
        calls = [ModelCall(t=msg.t, **r) for r in self.sink.drain()]
        return [*calls, *out] if calls else out

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def read_config(path: str | Path) -> ConeqsaConfig:
    """A ``coneqsa.toml``: through ``coneqsa.config.load_config`` (every problem named) when the config
    package's loader is installed, else a plain TOML read validated by the models (first problem)."""
    try:
        from coneqsa.config.loader import load_config  # type: ignore[import-not-found]
    except ImportError:
        load_config = None
    if load_config is not None:
        return load_config(path)
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
        return ConeqsaConfig.model_validate(data)
    except OSError as exc:
        raise ValidationError(f"config: cannot read {p}", [Problem(str(p), "(file)", exc.strerror or "unreadable")]) \
            from None
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError(f"config: {p} is not TOML", [Problem(str(p), "(file)", str(exc))]) from None
    except pydantic.ValidationError as exc:
        err = exc.errors()[0]
        field = ".".join(str(x) for x in err["loc"])
        raise ValidationError(f"config: {field}: {err['msg']}", [Problem(str(p), field, err["msg"])]) from None
