"""What the model-backed reasoning roles cost, per method: requests, tokens, latency, cache hits,
fallbacks and model calls per step, summed from the episodes' ``ModelCall`` events and counters.

Only methods whose episodes ran roles on models get an entry, so the default (symbolic) bench's
summary is unchanged. Calls and tokens come from the logs (a replayed run shows the recorded
figures); ``requests_sent`` and ``cache_hits`` from the run's counters (a replayed run sends none; on a
cold cache, requests are calls plus retries, less calls that a cache hit or an open circuit answered).
A combined request (``understand``, ``stop_recheck``) is one call of its own role.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence

from coneqsa.bench.runner import BenchRun, Episode, event_types

__all__ = ["model_call_summary"]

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
