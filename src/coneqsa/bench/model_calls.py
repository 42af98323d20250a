"""What the model-backed reasoning roles cost, per method: requests, tokens, latency, cache hits,
fallbacks and model calls per step, summed from the episodes' ``ModelCall`` events and counters.

Only methods whose episodes ran roles on models get an entry, so the default (symbolic) bench's
summary is unchanged. Calls and tokens come from the logs (a replayed run shows the recorded
figures); ``requests_sent`` and ``cache_hits`` from the run's counters (a replayed run sends none; on a
cold cache, requests are calls plus retries, less calls that a cache hit or an open circuit answered).
A combined request (``understand``, ``stop_recheck``) is one call of its own role. ``fallback_count``
sums a run's fallbacks over its methods, for the warning (and the limit) of ``coneqsa bench`` and
``run``: a run whose model calls fell back must not pass for one that asked its models.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from coneqsa.bench.runner import BenchRun, Episode, event_types
from coneqsa.errors import ConEQsAError

__all__ = ["FallbackCount", "TooManyFallbacksError", "fallback_count", "model_call_summary"]

#: Roles called while exploring (per step) rather than once per question.
_STEP_ROLES = ("finishing", "stopping", "stop_recheck", "frontier_relevance")


def _one(episodes: Sequence[Episode]) -> dict[str, object]:
    calls = [e for ep in episodes for e in ep.events if e.type == "model_call"]
    steps = sum(ep.steps for ep in episodes)
    counts: Counter[str] = Counter()
    for ep in episodes:
        counts.update(ep.model_calls or {})
    faults: Counter[str] = Counter(f for c in calls for f in c.faults)
    fallbacks: Counter[str] = Counter(c.fallback for c in calls if c.fallback)
    by_role: Counter[str] = Counter(c.role for c in calls)
    latency = math.fsum(c.latency_s for c in calls)
    step_calls = sum(by_role[r] for r in _STEP_ROLES)
    return {
        "model_calls": len(calls),
        "attempts": sum(c.attempts for c in calls),
        "requests_sent": counts.get("model_requests", 0),
        "cache_hits": counts.get("model_cache_hits", 0),
        "fallbacks": sum(fallbacks.values()),
        "fallback_rate": round(sum(fallbacks.values()) / max(len(calls), 1), 4),
        "fallback_reasons": dict(sorted(fallbacks.items())),
        "faults": dict(sorted(faults.items())),
        "prompt_tokens": sum(c.prompt_tokens for c in calls),
        "completion_tokens": sum(c.completion_tokens for c in calls),
        "latency_s": round(latency, 3),
        "latency_ms_per_call": round(1000 * latency / max(len(calls), 1), 3),
        "steps": steps,
        "model_calls_per_step": round(len(calls) / max(steps, 1), 3),
        "requests_per_step": round(counts.get("model_requests", 0) / max(steps, 1), 3),
        "exploration_calls_per_step": round(step_calls / max(steps, 1), 3),
        "calls_by_role": dict(sorted(by_role.items())),
    }


def model_call_summary(run: BenchRun, methods: Sequence[str]) -> dict[str, dict[str, object]]:
    """One entry per method whose episodes used models (see the module docstring)."""
    out = {}
    for name in methods:
        eps = run.by_method(name)
        if any("model_call" in event_types(ep) for ep in eps):
            out[name] = _one(eps)
    return out


class TooManyFallbacksError(ConEQsAError):
    """More of a run's model calls fell back than ``--max-fallback-rate`` allows (its outputs are written)."""


@dataclass(frozen=True, slots=True)
class FallbackCount:
    """How many of a run's model calls fell back, and why (each ``model_call`` record's ``fallback``)."""

    calls: int
    fallbacks: int
    reasons: tuple[tuple[str, int], ...]  # the most frequent first

    @property
    def rate(self) -> float:
        return self.fallbacks / self.calls if self.calls else 0.0

    def line(self) -> str:
        """The warning, e.g. 552 of 555 model calls fell back to the symbolic reasoner (circuit-open 549, ...)."""
        why = ", ".join(f"{reason} {n}" for reason, n in self.reasons)
        return f"{self.fallbacks} of {self.calls} model calls fell back to the symbolic reasoner ({why})"

    def check(self, max_rate: float | None) -> None:
        """``TooManyFallbacksError`` when the share of calls that fell back is above ``max_rate``."""
        if max_rate is not None and self.rate > max_rate:
            raise TooManyFallbacksError(f"--max-fallback-rate {max_rate:g}: {self.fallbacks} of {self.calls} model "
                                        f"calls fell back, a rate of {self.rate:.4g} (the outputs are written)")


def fallback_count(costs: Mapping[str, Mapping[str, object]]) -> FallbackCount | None:
    """The fallbacks of ``model_call_summary``'s methods together; None when no method called a model."""
    if not costs:
        return None
    reasons: Counter[str] = Counter()
    for c in costs.values():
        reasons.update(c["fallback_reasons"])  # type: ignore[arg-type]
    calls = sum(int(c["model_calls"]) for c in costs.values())  # type: ignore[call-overload]
    ranked = tuple(sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0])))
    return FallbackCount(calls, sum(reasons.values()), ranked)
