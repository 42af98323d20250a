"""Fixtures shared by several test files, and the split of the suite: the fast default, and ``--full``.

``python -m pytest`` runs the fast suite: the unit and contract tests, leaving out those marked ``slow``
(whole benches, Redis services, subprocess round trips, real models). ``python -m pytest --full`` runs
everything, as ``.ci/run`` does. An explicit ``-m EXPR`` chooses for itself (``-m slow``: only the slow ones).
"""

from __future__ import annotations

import os
import signal

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--full", action="store_true", default=False,
                     help="run the full suite (as CI does), with the tests marked slow")


_LEFT_OUT = pytest.StashKey[int]()  # how many slow tests the fast suite left out


def _fast_only(config: pytest.Config) -> bool:
    return not config.getoption("--full") and not config.option.markexpr


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Without ``--full`` (or ``-m``), the slow tests are deselected, and the summary says how many."""
    if not _fast_only(config):
        return
    slow = [item for item in items if item.get_closest_marker("slow") is not None]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if item.get_closest_marker("slow") is None]
    config.stash[_LEFT_OUT] = len(slow)


def pytest_terminal_summary(terminalreporter, config: pytest.Config) -> None:
    n = config.stash.get(_LEFT_OUT, 0)
    if n:
        terminalreporter.write_line(f"fast suite: {n} slow tests left out; python -m pytest --full runs them too "
                                    "(the full suite, as .ci/run does)")


@pytest.fixture(autouse=True)
def _sigint_left_as_found():
    """A test must leave Ctrl-C's handler as it found it: a process that ignores SIGINT passes that on to every
    command a later test starts, whose Ctrl-C then does nothing."""
    before = signal.getsignal(signal.SIGINT)
    yield
    after = signal.getsignal(signal.SIGINT)
    if after is not before:
        signal.signal(signal.SIGINT, before)
        pytest.fail(f"the test left SIGINT's handler changed ({before!r} -> {after!r})")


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
