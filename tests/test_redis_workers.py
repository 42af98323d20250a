"""`coneqsa bench --executor workers` with two `coneqsa worker` processes equals the local bench, even when
one worker is killed mid-episode (its episode is reclaimed and run again)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coneqsa.bench.outdir import output_files
from coneqsa.runtime.redis.testing import LocalRedis

pytestmark = [pytest.mark.slow, pytest.mark.serial]  # Redis workers in subprocesses, killed on cue


def test_two_workers_one_killed_mid_episode_give_the_local_bench(tmp_path, redis_server_binary):
    from coneqsa.runtime.redis import connect

    srv = LocalRedis(tmp_path / "redis").start()
    env = {**os.environ, "CONEQSA_REDIS": srv.url}
    cli = [sys.executable, "-m", "coneqsa.cli"]
    args = ["-q", "bench", "--scenes", "2", "--methods", "coneqsa,memory-eqa"]
    workers = [subprocess.Popen([*cli, "worker", "--claim-idle-ms", "1500"], env=env, stderr=subprocess.DEVNULL)
               for _ in range(2)]
    try:
        bench = subprocess.Popen([*cli, *args, "--executor", "workers", "--out", str(tmp_path / "w")], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        client = connect(srv.url)
        victim = None
        deadline = time.monotonic() + 90
        while victim is None and time.monotonic() < deadline and bench.poll() is None:
            if client.exists("coneqsa:jobs") and client.xlen("coneqsa:run:r1:results") < 4:
                busy = [c for c in client.xinfo_consumers("coneqsa:jobs", "workers") if c["pending"] > 0]
                if busy:
                    pid = int(busy[0]["name"].decode().rsplit("-", 1)[1])
                    victim = next(w for w in workers if w.pid == pid)
            time.sleep(0.05)
        assert victim is not None, "no worker was seen mid-episode"
        os.kill(victim.pid, signal.SIGKILL)
        _, err = bench.communicate(timeout=180)
        assert bench.returncode == 0, err
        subprocess.run([*cli, *args, "--out", str(tmp_path / "local")], check=True, env={
            k: v for k, v in env.items() if k != "CONEQSA_REDIS"}, stdout=subprocess.DEVNULL)
    finally:
        for w in workers:
            if w.poll() is None:
                w.send_signal(signal.SIGTERM)
        for w in workers:
            try:
                w.wait(timeout=20)
            except subprocess.TimeoutExpired:
                w.kill()
        srv.stop()
    local, remote = output_files(tmp_path / "local"), output_files(tmp_path / "w")
    assert Path("summary.json") in local and local.keys() == remote.keys()
    assert [f for f in local if local[f] != remote[f]] == []


def test_unreadable_entries_on_the_results_stream_are_dead_lettered_and_the_bench_goes_on(tmp_path, capsys,
                                                                                           redis_server_binary):
    """Entries another program left on a run's results stream never end the bench: each is dead-lettered
    and said on stderr in one line, and the episodes are the ones the worker ran."""
    import threading

    from coneqsa.bench.redis_runners import workers_runner
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.runtime.redis import Keys, connect
    from coneqsa.runtime.redis.workers import Worker

    srv = LocalRedis(tmp_path / "redis").start()
    try:
        client, keys = connect(srv.url), Keys("res")
        results = "res:run:r1:results"  # the first run of a fresh prefix
        bad = [{"x": "1"}, {"meta": "not json", "log": ""}, {"meta": json.dumps({"method": "coneqsa"}), "log": ""},
               {"meta": json.dumps({"method": "nope", "index": 0, "steps": 1, "wall_s": 0, "calls": {}}), "log": ""},
               {"meta": json.dumps({"method": "coneqsa", "index": 0, "steps": 1, "wall_s": 0, "calls": {}}),
                "log": "{not a message}"}]
        for fields in bad:
            client.xadd(results, fields)
        worker = Worker(connect(srv.url), keys, url=srv.url)
        th = threading.Thread(target=worker.serve, daemon=True)
        th.start()
        run = workers_runner(srv.url, prefix="res", timeout_s=120)(generate_dataset("test", 1, 0), ["coneqsa"])
        worker.stopped = True
        th.join(timeout=30)
        dead = [f for _, f in client.xrange(keys.dead)]
    finally:
        srv.stop()
    assert [(e.method, e.scenario_index) for e in run.episodes] == [("coneqsa", 0)] and run.episodes[0].events
    assert len(dead) == len(bad) and all(f[b"role"] == b"bench" for f in dead)
    said = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("bench: skipped entry ")]
    assert len(said) == len(bad) and all(results in ln for ln in said), said
