"""Episodes over machines: ``coneqsa worker`` processes take whole episodes from a jobs stream.

The bench writes the dataset (scenes inline) once under its run, then one job per (method, scenario
index) to ``P:jobs``; workers of the ``workers`` consumer group run each episode with the embedded
runtime and, in one MULTI, XADD its log to the run's results stream and XACK the job. A worker
heartbeats its job (XCLAIM to itself, resetting the idle time) while the episode runs, so only a
dead worker's job goes idle: another worker reclaims it with XAUTOCLAIM and runs it again. Episodes
are deterministic, so a job run twice gives the same log; the bench keeps the first result.

A job carries its method's whole spec and the identity of each role's code: a worker that lacks a
plugin (or holds another version of it) answers the job with an error naming it instead of running
it, and one whose plugin raises answers with the episode's failure; either way the bench hears at once.
Each worker keeps a key of its own alive (``P:worker:<name>``, a few seconds' TTL, renewed while it
waits and while it runs an episode); the bench stops with a message when no such key has been seen for a
while, rather than waiting for results that cannot come (``live_workers``).
"""

from __future__ import annotations

import json
import os
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

from coneqsa.dataset.io import load_dataset
from coneqsa.dataset.schema import Dataset
from coneqsa.errors import ConEQsAError
from coneqsa.methods import ImplementationError, MethodSpec, ResolvedMethod
from coneqsa.protocol.codec import to_line
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.runtime.redis._client import translate
from coneqsa.runtime.redis._episodes import EpisodeConfig
from coneqsa.runtime.redis._errors import BrokerError
from coneqsa.runtime.redis._keys import Keys

__all__ = ["GROUP", "Worker", "dataset_key", "ensure_jobs_group", "job_fields", "jobs_key", "live_workers",
           "results_key"]

GROUP = "workers"


def jobs_key(keys: Keys) -> str:
    return f"{keys.prefix}:jobs"


def dataset_key(keys: Keys, run: str) -> str:
    return f"{keys.run(run)}:dataset"


def results_key(keys: Keys, run: str) -> str:
    return f"{keys.run(run)}:results"


def ensure_jobs_group(client: Any, keys: Keys, url: str) -> None:
    with translate(url, "creating the workers group"):
        try:
            client.xgroup_create(jobs_key(keys), GROUP, id="$", mkstream=True)
        except Exception as exc:
            if "BUSYGROUP" not in str(exc):
                raise


def job_fields(run: str, method: ResolvedMethod, index: int, seed: int) -> dict[str, str]:
    """The jobs-stream entry of one episode: the run, and the method's spec with its code's identity."""
    job = {"method": method.spec.model_dump(mode="json"), "code": method.identities(), "index": index, "seed": seed}
    return {"run": run, "job": json.dumps(job)}


def alive_key(keys: Keys, name: str) -> str:
    return f"{keys.prefix}:worker:{name}"


def live_workers(client: Any, keys: Keys) -> int:
    """How many workers have renewed their alive key within its TTL (any machine, this prefix)."""
    return sum(1 for _ in client.scan_iter(match=f"{keys.prefix}:worker:*", count=100))


class Worker:
    """One episode at a time; ``run_once`` takes (or reclaims) a job and runs it."""

    def __init__(self, client: Any, keys: Keys, *, claim_idle_ms: int = 10_000, url: str = "",
                 log: Callable[[str], None] | None = None) -> None:
        self.client, self.keys, self.claim_idle_ms, self._url = client, keys, claim_idle_ms, url
        self.name = f"worker-{socket.gethostname()}-{os.getpid()}"
        self.toolkit = Toolkit()
        self._datasets: dict[str, Dataset] = {}
        self._log = log or (lambda _line: None)
        self.done = 0
        self.stopped = False
        self._alive_s = max(10, int(3 * claim_idle_ms / 1000))  # outlives the longest gap between two beats
        ensure_jobs_group(client, keys, url)

    def beat(self) -> None:
        """Renew this worker's alive key (what the bench watches)."""
        self.client.set(alive_key(self.keys, self.name), "1", ex=self._alive_s)

    def serve(self) -> None:
        while not self.stopped:
            try:
                self.run_once()
            except BrokerError as exc:
                self._log(f"worker: {exc}; retrying in 1 s")
                time.sleep(1.0)

    def run_once(self, block_ms: int = 1000) -> int:
        with translate(self._url, "taking a job"):
            self.beat()
            _n, claimed, *_ = self.client.xautoclaim(jobs_key(self.keys), GROUP, self.name, self.claim_idle_ms,
                                                     "0-0", count=1)
            entries = [(e, f) for e, f in claimed if f]
            if entries:
                self._log(f"worker: reclaimed job {entries[0][0].decode()} of a dead worker")
            else:
                got = self.client.xreadgroup(GROUP, self.name, {jobs_key(self.keys): ">"}, count=1, block=block_ms)
                entries = [x for _s, es in got or () for x in es]
        for eid, fields in entries:
            self._run(eid, fields)
        return len(entries)

    def _run(self, eid: bytes, fields: dict) -> None:
        try:
            run = fields[b"run"].decode()
            job = json.loads(fields[b"job"])
            spec = MethodSpec.model_validate(job["method"])
            code = {str(k): str(v) for k, v in dict(job.get("code") or {}).items()}
            name, index, seed = spec.name, int(job["index"]), int(job["seed"])
            if not Keys.valid_run(run):
                raise ValueError("bad run id")
            ds = self._dataset(run)
            sc = ds.scenarios[index]
        except (KeyError, ValueError, TypeError, IndexError, ConEQsAError) as exc:
            with translate(self._url, "dead-lettering a job"):
                self.client.xadd(self.keys.dead, {"role": "worker", "stream": jobs_key(self.keys), "entry": eid,
                                                  "reason": f"bad job: {exc}"[:2000]}, maxlen=10_000, approximate=True)
                self.client.xack(jobs_key(self.keys), GROUP, eid)
            return
        try:
            method = EpisodeConfig(method=spec, code=code, seed=seed, scenario=sc).resolved()
        except ConEQsAError as exc:  # a plugin this worker lacks, or other code for it: the bench stops, naming it
            self._log(f"worker: cannot run {name}: {exc}")
            self._answer(run, eid, {"method": name, "index": index, "error": f"worker {self.name}: {exc}"}, "")
            return
        beat = threading.Event()
        hb = threading.Thread(target=self._heartbeat, args=(eid, beat), daemon=True)
        hb.start()
        try:
            r = run_scenario(sc, method, seed=seed, toolkit=self.toolkit)
        except ImplementationError as exc:  # the plugin raised: this episode fails, naming it
            self._answer(run, eid, {"method": name, "index": index, "failure": str(exc)}, "")
            return
        except Exception as exc:  # never die of an episode: the bench hears what broke, the worker goes on
            self._log(f"worker: {name} on {sc.id} failed: {type(exc).__name__}: {exc}")
            self._answer(run, eid, {"method": name, "index": index,
                                    "error": f"worker {self.name}: {name} on {sc.id} failed: {type(exc).__name__}: "
                                             f"{exc}"}, "")
            return
        finally:
            beat.set()
            hb.join()
        result = {"method": name, "index": index, "steps": r.steps, "wall_s": r.wall_s, "calls": r.model_calls}
        self._answer(run, eid, result, "\n".join(to_line(e) for e in r.events))
        self.done += 1

    def _answer(self, run: str, eid: bytes, meta: dict, log: str) -> None:
        """The job's result on the run's results stream and the job acknowledged, in one MULTI."""
        with translate(self._url, "writing a result"), self.client.pipeline(transaction=True) as p:
            p.xadd(results_key(self.keys, run), {"meta": json.dumps(meta), "log": log})
            p.expire(results_key(self.keys, run), 24 * 3600)
            p.xack(jobs_key(self.keys), GROUP, eid)
            p.execute()

    def _heartbeat(self, eid: bytes, stop: threading.Event) -> None:
        """Keep the job ours while it runs: XCLAIM to ourselves resets its idle time."""
        while not stop.wait(self.claim_idle_ms / 4000):
            try:
                self.client.xclaim(jobs_key(self.keys), GROUP, self.name, 0, [eid], justid=True)
                self.beat()
            except Exception as exc:  # a missed beat only risks a duplicate run, which is harmless
                self._log(f"worker: heartbeat failed: {type(exc).__name__}")

    def _dataset(self, run: str) -> Dataset:
        if run not in self._datasets:
            raw = self.client.get(dataset_key(self.keys, run))
            if raw is None:
                raise KeyError(f"no dataset for run {run}")
            self._datasets = {run: load_dataset(raw, check_scenes=False)}
        return self._datasets[run]
