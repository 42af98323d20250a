"""What the OpenAI-compatible backend costs on a loopback server that answers as the symbolic reasoner.

Runs ``coneqsa`` and ``explore-eqa`` on N scenarios of the test split three ways: embedded (symbolic),
every reasoning role on the delegating server (cache in record mode), and the same again replayed
from the cache; then once against a server that answers HTTP 500 to everything. Prints whether the
answers match the embedded run, and per method: model calls, HTTP requests (the record run starts on an
empty cache), tokens, latency, calls and requests per step, fallbacks, and the calls by role (roles on one
model share requests: ``understand`` is parse + urgency + dependencies, ``stop_recheck`` a stop check
with the Finishing Module's re-check). Asserts nothing.

    python benchmarks/openai_backend.py [--scenes 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from coneqsa.bench.model_calls import model_call_summary
from coneqsa.bench.runner import run_episodes
from coneqsa.config.models import CacheSettings, ConeqsaConfig, RoleSettings
from coneqsa.dataset.generator import generate_dataset
from coneqsa.reasoning.openai.backends import REASONING_ROLES
from coneqsa.reasoning.openai.testing import SymbolicServer

METHODS = ["coneqsa", "explore-eqa"]


def _config(url: str, cache: CacheSettings, retries: int) -> ConeqsaConfig:
    rs = RoleSettings(backend="openai", base_url=url, model="symbolic-delegate", max_retries=retries)
    return ConeqsaConfig(roles={r: rs for r in REASONING_ROLES}, cache=cache)


def _answers(run) -> list[tuple[str, str, str]]:
    return [(e.method, ev.qid, ev.answer) for e in run.episodes for ev in e.events if ev.type == "answered"]


def _report(label: str, run, base, wall: float) -> None:
    same = _answers(run) == _answers(base)
    print(f"\n{label}: {wall:.1f} s wall; answers equal to the embedded run: {same}")
    for name, c in model_call_summary(run, METHODS).items():
        print(f"  {name:12s} calls {c['model_calls']:4d}  requests sent {c['requests_sent']:4d}  cache hits "
              f"{c['cache_hits']:4d}  tokens {c['prompt_tokens']}+{c['completion_tokens']}  latency "
              f"{c['latency_ms_per_call']:.1f} ms/call  steps {c['steps']}  calls/step {c['model_calls_per_step']:.2f} "
              f"(exploration {c['exploration_calls_per_step']:.2f}; requests/step {c['requests_per_step']:.2f})  "
              f"fallbacks {c['fallbacks']} "
              f"{c['fallback_reasons']}")
        print(f"  {'':12s} by role {c['calls_by_role']}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=3)
    args = ap.parse_args()
    ds = generate_dataset("test", args.scenes, 0)
    t0 = time.perf_counter()
    base = run_episodes(ds, METHODS)
    print(f"embedded: {time.perf_counter() - t0:.1f} s wall, {sum(e.steps for e in base.episodes)} steps")
    with tempfile.TemporaryDirectory() as tmp, SymbolicServer() as url:
        for mode in ("record", "replay"):
            t0 = time.perf_counter()
            run = run_episodes(ds, METHODS, config=_config(url, CacheSettings(dir=Path(tmp), mode=mode), 3))
            _report(f"delegating server, cache {mode}", run, base, time.perf_counter() - t0)
    with SymbolicServer(fail_status=500) as url:
        t0 = time.perf_counter()
        run = run_episodes(ds, METHODS, config=_config(url, CacheSettings(), 0))
        _report("server answering HTTP 500 (no retries)", run, base, time.perf_counter() - t0)


if __name__ == "__main__":
    main()
