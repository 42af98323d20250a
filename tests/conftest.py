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
