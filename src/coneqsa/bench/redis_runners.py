"""The bench's episode runners over Redis: lockstep (the kernel drives `coneqsa serve all`) and workers
(whole episodes run by `coneqsa worker`). Both are drop-ins for ``bench.runner.run_episodes``: same
arguments, same ``BenchRun``, results keyed by (method, scenario index) whatever the order. An entry of a
run's reply or results stream that cannot be read is dead-lettered and reported in one line on stderr;
the run goes on waiting for the real one."""

from __future__ import annotations

import concurrent.futures as cf
import json
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

from coneqsa.bench.runner import BenchRun, Episode
from coneqsa.config.models import ConeqsaConfig
from coneqsa.dataset.io import dump_dataset, with_inline_scenes
from coneqsa.dataset.schema import Dataset
from coneqsa.errors import MessageError
from coneqsa.logline import log_line
from coneqsa.methods import MethodLike, resolve
from coneqsa.protocol.codec import decode
from coneqsa.runtime.redis import BrokerError, DeliveryError, Keys, connect
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._errors import PluginFailed
from coneqsa.runtime.redis.lockstep import new_run, run_episode
from coneqsa.runtime.redis.workers import (
    dataset_key,
    ensure_jobs_group,
    job_fields,
    jobs_key,
    live_workers,
    results_key,
)

__all__ = ["lockstep_runner", "workers_runner"]

Runner = Callable[..., BenchRun]
#: How long the bench waits without seeing any worker before it gives up (a live worker renews its alive
#: key every second or so).
NO_WORKER_S = 30.0


def lockstep_runner(url: str, *, prefix: str = "coneqsa", timeout_s: float = 120.0) -> Runner:
    """A drop-in for ``bench.runner.run_episodes`` that runs every episode in lockstep over Redis.

    ``workers`` episodes run at once (threads: the work is in the services). Results are keyed by
    (method, scenario index), so they do not depend on ``workers``.
    """
    keys = Keys(prefix)

    def run_episodes(dataset: Dataset, methods: Sequence[MethodLike], *, workers: int = 1, seed: int = 0,
                     base_dir: str | Path | None = None, on_done: Callable[[Episode], None] | None = None,
                     finished: Mapping[tuple[str, int], Episode] | None = None,
                     config: ConeqsaConfig | None = None) -> BenchRun:
        configs = {m.name: m for m in (resolve(x) for x in methods)}
        names = list(configs)
        client = connect(url)
        run = new_run(client, keys, url)
        jobs = [(name, i) for name in names for i in range(len(dataset.scenarios))]
        t0 = time.perf_counter()

        def one(job: tuple[str, int]) -> Episode:
            name, i = job
            sc = dataset.scenarios[i]
            try:
                r = run_episode(client, keys, run, sc, configs[name], seed=seed, base_dir=base_dir,
                                timeout_s=timeout_s, url=url, settings=config, log=log_line)
            except PluginFailed as exc:  # a plugin raised in a service: this episode fails, the others go on
                return Episode(name, i, sc.id, (), 0, 0.0, {}, (), failure=str(exc))
            return Episode(name, i, sc.id, r.events, r.steps, r.wall_s, r.model_calls)

        results: dict[tuple[str, int], Episode] = {j: finished[j] for j in jobs if finished and j in finished}
        with cf.ThreadPoolExecutor(max(1, workers)) as pool:
            for ep in pool.map(one, [j for j in jobs if j not in results]):
                results[(ep.method, ep.scenario_index)] = ep
                if on_done:
                    on_done(ep)
        return BenchRun(tuple(results[j] for j in jobs), time.perf_counter() - t0, max(1, workers))

    return run_episodes


def workers_runner(url: str, *, prefix: str = "coneqsa", timeout_s: float = 3600.0,
                   no_worker_s: float = NO_WORKER_S) -> Callable[..., BenchRun]:
    """A drop-in for ``bench.runner.run_episodes`` that enqueues the episodes for ``coneqsa worker``; it
    gives up when no worker has been seen for ``no_worker_s``."""
    keys = Keys(prefix)

    def run_episodes(dataset: Dataset, methods: Sequence[MethodLike], *, workers: int = 1, seed: int = 0,
                     base_dir: str | Path | None = None, on_done: Callable[[Episode], None] | None = None,
                     finished: Mapping[tuple[str, int], Episode] | None = None,
                     config: ConeqsaConfig | None = None) -> BenchRun:
        if config is not None:
            raise BrokerError("--config: `coneqsa worker` runs the symbolic backends; use --runtime redis or a "
                              "local run")
        configs = {m.name: m for m in (resolve(x) for x in methods)}
        names = list(configs)
        client = connect(url)
        run = new_run(client, keys, url)
        ensure_jobs_group(client, keys, url)
        t0 = time.perf_counter()
        inline = with_inline_scenes(dataset, base_dir)
        jobs = [(name, i) for name in names for i in range(len(dataset.scenarios))]
        results: dict[tuple[str, int], Episode] = {j: finished[j] for j in jobs if finished and j in finished}
        todo = [j for j in jobs if j not in results]
        with translate(url, "enqueuing episodes"):
            client.set(dataset_key(keys, run), dump_dataset(inline), ex=24 * 3600)
            pipe = client.pipeline(transaction=False)
            for name, i in sorted(todo, key=lambda j: (j[1], names.index(j[0]))):
                pipe.xadd(jobs_key(keys), job_fields(run, configs[name], i, seed), maxlen=100_000, approximate=True)
            pipe.execute()
        cursor, started = b"0-0", time.monotonic()
        deadline, checked, seen = started + timeout_s, started, started
        try:
            while len(results) < len(jobs):
                now = time.monotonic()
                missing = len(jobs) - len(results)
                if now > deadline:
                    raise DeliveryError(f"{missing} episode(s) not done in {timeout_s:g} s "
                                        "(is a `coneqsa worker` running on this Redis and prefix?)")
                if now - checked > min(5.0, no_worker_s / 4):
                    checked = now
                    seen = _check_workers(client, keys, url, now, seen, missing, no_worker_s)
                with translate(url, "collecting results"):
                    got = client.xread({results_key(keys, run): cursor}, count=16, block=1000)
                for _s, entries in got or ():
                    for eid, f in entries:
                        cursor = eid
                        ep = _result(f, dataset, names)
                        if isinstance(ep, str):
                            _unreadable(client, keys, results_key(keys, run), eid, f, ep, url)
                            continue
                        key = (ep.method, ep.scenario_index)
                        if key in results:
                            continue  # a reclaimed job that ran twice: same log, keep the first
                        results[key] = ep
                        if on_done:
                            on_done(ep)
        finally:
            with translate(url, "cleaning up the run"):
                client.delete(dataset_key(keys, run), results_key(keys, run))
        return BenchRun(tuple(results[j] for j in jobs), time.perf_counter() - t0, max(1, workers))

    return run_episodes


def _result(fields: dict[bytes, bytes], dataset: Dataset, names: Sequence[str]) -> Episode | str:
    """The episode a worker wrote on the results stream, or why the entry cannot be read. A worker that could
    not run the method (it lacks a plugin, say) stops the bench, naming why; a plugin that raised gives the
    episode's failure."""
    try:
        meta = json.loads(fields[b"meta"])
        key = (str(meta["method"]), int(meta["index"]))
        if key[0] not in names or not 0 <= key[1] < len(dataset.scenarios):
            return f"a result for {key}, which this run did not ask for"
        sid = dataset.scenarios[key[1]].id
        if "error" in meta:
            raise DeliveryError(f"{key[0]} on {sid}: {meta['error']}")
        if "failure" in meta:
            return Episode(key[0], key[1], sid, (), 0, 0.0, {}, (), failure=str(meta["failure"]))
        events = tuple(decode(line, where="log") for line in fields[b"log"].split(b"\n") if line)
        return Episode(key[0], key[1], sid, events, int(meta["steps"]), float(meta["wall_s"]),
                       {str(k): int(v) for k, v in meta["calls"].items()})
    except MessageError as exc:
        return f"its log does not decode: {exc.problems[0] if exc.problems else exc}"
    except (KeyError, TypeError, ValueError, AttributeError) as exc:  # ValueError: JSON, UTF-8, numbers
        return f"not a worker's result ({type(exc).__name__}: {str(exc)[:120]})"


def _unreadable(client, keys: Keys, stream: str, eid: bytes, fields: dict[bytes, bytes], reason: str, url: str) -> None:
    """Dead-letter an entry of a run's stream that cannot be read, and say so on stderr."""
    log_line(f"bench: skipped entry {eid.decode(errors='replace')} of {stream}: {reason}")
    payload = b" ".join(k + b"=" + v[:256] for k, v in fields.items())[:1024]
    with translate(url, "dead-lettering a result"):
        client.xadd(keys.dead, {"role": "bench", "stream": stream, "entry": eid, "reason": reason[:2000],
                                "payload": payload}, maxlen=10_000, approximate=True)


def _check_workers(client: object, keys: Keys, url: str, now: float, seen: float, missing: int,
                   limit_s: float) -> float:
    """When a worker was last seen alive (``now`` if one is); stops the bench when none has been for
    ``limit_s``: the episodes left cannot finish, and waiting would hang it."""
    with translate(url, "checking the workers"):
        if live_workers(client, keys):
            return now
    if now - seen < limit_s:
        return seen
    raise DeliveryError(f"no `coneqsa worker` alive on this Redis and prefix for {now - seen:.0f} s; {missing} "
                        "episode(s) not done. Start one (`coneqsa worker --redis URL`) and rerun with --resume: "
                        "finished episodes are kept")
