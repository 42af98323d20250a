"""The example plugin, installed: coneqsa lists its methods, runs them, and every runtime gives the same bytes.

Run with the plugin installed (``pip install -e examples/plugin``); the Redis tests need redis-server.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("coneqsa_example_plugin", reason="the example plugin is not installed "
                    "(pip install -e examples/plugin)")

from coneqsa.bench.outdir import output_files

CLI = [sys.executable, "-m", "coneqsa.cli"]
METHODS = "cheapest-first,margin-stop"


def _coneqsa(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, env=env, timeout=600)


@pytest.mark.slow
def test_coneqsa_lists_the_plugin_methods_beside_the_built_in_ones() -> None:
    listed = _coneqsa("methods")
    assert listed.returncode == 0, listed.stderr
    lines = {line.split()[0]: line for line in listed.stdout.splitlines()}
    for name in ("coneqsa", "explore-eqa", "cheapest-first", "margin-stop"):
        assert name in lines
    assert "[coneqsa-example-plugin 0.1.0]" in lines["cheapest-first"]
    assert "[coneqsa-example-plugin" not in lines["coneqsa"]
    impls = _coneqsa("methods", "implementations").stdout
    assert "cheapest-first" in impls and "margin" in impls
    shown = _coneqsa("methods", "show", "margin-stop", "--toml").stdout
    assert 'use = "margin"' in shown and "margin = 0.5" in shown


def test_the_plugins_rules_are_the_ones_that_run() -> None:
    from coneqsa_example_plugin.scheduler import CheapestFirst
    from coneqsa_example_plugin.stopping import MarginStop

    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.methods import resolve
    from coneqsa.runtime.embedded import run_scenario

    m = resolve("cheapest-first")
    assert m.implementation("pool").obj is CheapestFirst and m.plugins()["pool"].startswith("cheapest-first")
    sc = generate_dataset("test", 1, 0).scenarios[0]
    log = run_scenario(sc, m).events
    # The pool's scores are the plugin's: an urgent question 100 minus its cost, any other minus its cost.
    scores = [e.priority for e in log if e.type == "enqueued"]
    assert scores and all(s <= 0.0 or 90.0 < s <= 100.0 for s in scores)
    assert resolve("margin-stop").implementation("stopping").obj is MarginStop
    stops = [e.reason for e in run_scenario(sc, "margin-stop").events if e.type == "stop_checked" and e.stop]
    assert stops and all(not r.startswith("confident") for r in stops)  # the built-in rule's reason never shows


@pytest.mark.slow
def test_embedded_redis_lockstep_and_workers_give_the_same_bytes(tmp_path: Path) -> None:
    from coneqsa.runtime.redis.testing import LocalRedis, find_redis_server

    if find_redis_server() is None:
        if os.environ.get("CONEQSA_REQUIRE_REDIS") == "1":
            pytest.fail("CONEQSA_REQUIRE_REDIS=1 but redis-server is not installed")
        pytest.skip("redis-server not installed (Debian: apt-get install redis-server)")
    args = ["-q", "bench", "--scenes", "2", "--methods", f"{METHODS},coneqsa"]
    local = _coneqsa(*args, "--out", str(tmp_path / "local"))
    assert local.returncode == 0, local.stderr
    srv = LocalRedis(tmp_path / "redis").start()
    env = {**os.environ, "CONEQSA_REDIS": srv.url}
    services = subprocess.Popen([*CLI, "serve", "all"], env=env, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([*CLI, "worker"], env=env, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        lockstep = _coneqsa(*args, "--runtime", "redis", "--out", str(tmp_path / "lockstep"), env=env)
        assert lockstep.returncode == 0, lockstep.stderr
        workers = _coneqsa(*args, "--executor", "workers", "--out", str(tmp_path / "workers"), env=env)
        assert workers.returncode == 0, workers.stderr
    finally:
        for proc in (services, worker):
            proc.send_signal(signal.SIGTERM)
        for proc in (services, worker):
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
        srv.stop()
    want = output_files(tmp_path / "local")
    assert Path("summary.json") in want and len([f for f in want if f.suffix == ".jsonl"]) == 6
    for name in ("lockstep", "workers"):
        got = output_files(tmp_path / name)
        assert got.keys() == want.keys(), name
        assert [f for f in want if want[f] != got[f]] == [], name
    shutil.rmtree(tmp_path / "redis", ignore_errors=True)


def test_the_plugins_classes_pass_coneqsas_conformance_checks() -> None:
    from coneqsa_example_plugin.scheduler import CheapestFirst, CheapestFirstParams
    from coneqsa_example_plugin.stopping import MarginParams, MarginStop

    from coneqsa.methods.checker import check_scheduler, check_stop_rule

    check_scheduler(lambda: CheapestFirst(CheapestFirstParams()))
    check_stop_rule(lambda: MarginStop(MarginParams()))


def test_installing_the_plugin_leaves_the_default_bench_as_it_was() -> None:
    from coneqsa.cli.bench import _methods
    from coneqsa.methods import METHODS, method_names

    assert {"cheapest-first", "margin-stop"} <= set(method_names())
    assert [m.name for m in _methods("all", None)] == list(METHODS)  # 'all' is the built-in methods
    assert [m.name for m in _methods("coneqsa,cheapest-first", None)] == ["coneqsa", "cheapest-first"]
