"""Fixtures shared by several test files."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session")
def redis_server_binary() -> str:
    """The redis-server a Redis test starts its own server from: skipped without one, or failed when
    ``CONEQSA_REQUIRE_REDIS=1`` (as ``.ci/run`` sets) says it must be there."""
    from coneqsa.runtime.redis.testing import find_redis_server

    if os.environ.get("CONEQSA_REQUIRE_REDIS") != "1":
        pytest.importorskip("redis", reason="the redis extra is not installed")
    path = find_redis_server()
    if path is None:
        if os.environ.get("CONEQSA_REQUIRE_REDIS") == "1":
            pytest.fail("CONEQSA_REQUIRE_REDIS=1 but redis-server is not installed")
        pytest.skip("redis-server not installed (Debian: apt-get install redis-server)")
    return str(path)


@pytest.fixture(scope="session")
def scenario():
    """The first scenario of the default test split (the model-backend tests run it)."""
    from coneqsa.dataset.generator import generate_dataset

    return generate_dataset("test", 1, 0).scenarios[0]


@pytest.fixture(scope="session")
def embedded(scenario):
    """coneqsa's embedded (symbolic) run of ``scenario``: what a model backend must reproduce."""
    from coneqsa.methods import method
    from coneqsa.runtime.embedded import Toolkit, run_scenario

    return run_scenario(scenario, method("coneqsa"), toolkit=Toolkit())
