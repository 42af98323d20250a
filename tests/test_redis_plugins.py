"""Plugins on the Redis runtimes: a service or worker without the plugin refuses in one line naming it, and a
bench whose workers are gone stops with a message instead of waiting for results that cannot come."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method, resolve
from coneqsa.runtime.redis import DeliveryError, Keys, connect
from coneqsa.runtime.redis.testing import LocalRedis

pytestmark = pytest.mark.slow  # Redis servers and subprocesses

TOY = '''
class FirstCome:
    """Earliest arrival first (a toy scheduler, importable only where its folder is on the path)."""

    Params = None
    gate = True
    uses_costs = False
    order = "score"

    def __init__(self, params):
        pass

    def scores(self, view):
        return {q.qid: -q.arrival_t for q in view.questions}


class Exploding(FirstCome):
    def scores(self, view):
        raise ZeroDivisionError("the plugin divided by zero")
'''


@pytest.fixture
def toy(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """A method whose pool is a module on this process's path only (the services' and workers' lack it)."""
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "toy_scheduler.py").write_text(textwrap.dedent(TOY))
    monkeypatch.syspath_prepend(str(folder))
    return resolve(method("coneqsa").renamed("toy").with_component("pool", use="toy_scheduler:FirstCome"))


def _stop(*procs: subprocess.Popen) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()


def test_services_without_the_plugin_refuse_the_episode_naming_it(tmp_path, redis_server_binary, toy):
    from coneqsa.runtime.redis.lockstep import new_run, run_episode

    srv = LocalRedis(tmp_path / "redis").start()
    env = {**os.environ, "CONEQSA_REDIS": srv.url}
    services = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "serve", "all"], env=env,
                                stderr=subprocess.DEVNULL)
    try:
        client = connect(srv.url)
        sc = generate_dataset("test", 1, 0).scenarios[0]
        with pytest.raises(DeliveryError) as err:
            run_episode(client, Keys("coneqsa"), new_run(client, Keys("coneqsa")), sc, toy, timeout_s=60,
                        url=srv.url)
    finally:
        _stop(services)
        srv.stop()
    text = str(err.value)
    assert "cannot import 'toy_scheduler'" in text and "pool.use" in text, text
    assert "\n" not in text.strip()


def test_a_worker_without_the_plugin_stops_the_bench_naming_it(tmp_path, redis_server_binary, toy):
    from coneqsa.bench.redis_runners import workers_runner

    srv = LocalRedis(tmp_path / "redis").start()
    env = {**os.environ, "CONEQSA_REDIS": srv.url}
    worker = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "worker"], env=env, stderr=subprocess.DEVNULL)
    try:
        ds = generate_dataset("test", 1, 0)
        t0 = time.monotonic()
        with pytest.raises(DeliveryError) as err:
            workers_runner(srv.url, timeout_s=120)(ds, [toy])
        took = time.monotonic() - t0
    finally:
        _stop(worker)
        srv.stop()
    assert "toy on test-000: worker worker-" in str(err.value) and "cannot import 'toy_scheduler'" in str(err.value)
    assert took < 120  # it did not wait for the deadline


def test_a_bench_whose_workers_died_stops_with_a_message(tmp_path, redis_server_binary):
    from coneqsa.bench.redis_runners import workers_runner

    srv = LocalRedis(tmp_path / "redis").start()
    env = {**os.environ, "CONEQSA_REDIS": srv.url}
    worker = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "worker"], env=env, stderr=subprocess.DEVNULL)
    try:
        client = connect(srv.url)
        deadline = time.monotonic() + 300

        while time.monotonic() < deadline and not list(client.scan_iter(match="coneqsa:worker:*")):
            time.sleep(0.1)  # until the worker is serving
        assert list(client.scan_iter(match="coneqsa:worker:*")), "the worker never started"
        os.kill(worker.pid, signal.SIGKILL)
        worker.wait()
        client.delete(*client.scan_iter(match="coneqsa:worker:*"))  # its key would expire within 10 s
        ds = generate_dataset("test", 2, 0)
        gone = r"no `coneqsa worker` alive on this Redis and prefix for \d+ s; 4 episode\(s\) not done"
        with pytest.raises(DeliveryError, match=gone):
            workers_runner(srv.url, timeout_s=300, no_worker_s=3.0)(ds, ["coneqsa", "explore-eqa"])
    finally:
        _stop(worker)
        srv.stop()


def test_a_plugin_that_raises_in_a_service_fails_its_episodes_and_the_others_finish(tmp_path, redis_server_binary,
                                                                                    toy):
    from coneqsa.bench.redis_runners import lockstep_runner

    srv = LocalRedis(tmp_path / "redis").start()
    folder = tmp_path / "plugins"
    path = os.pathsep.join(p for p in (str(folder), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "CONEQSA_REDIS": srv.url, "PYTHONPATH": path}  # the services have the plugin this time
    services = subprocess.Popen([sys.executable, "-m", "coneqsa.cli", "serve", "all"], env=env,
                                stderr=subprocess.DEVNULL)
    try:
        ds = generate_dataset("test", 1, 0)
        boom = resolve(method("coneqsa").renamed("boom").with_component("pool", use="toy_scheduler:Exploding"))
        run = lockstep_runner(srv.url, timeout_s=120)(ds, ["explore-eqa", boom])
    finally:
        _stop(services)
        srv.stop()
    (failed,) = run.by_method("boom")
    assert failed.failure is not None and not failed.events
    assert "'toy_scheduler:Exploding' (dotted path) raised ZeroDivisionError in scores()" in failed.failure
    (fine,) = run.by_method("explore-eqa")
    assert fine.failure is None and fine.events
