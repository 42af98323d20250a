"""Fixtures shared by several test files, and the split of the suite: the fast default, and ``--full``.

``python -m pytest`` runs the fast suite: the unit and contract tests, leaving out those marked ``slow``
(whole benches, Redis services, subprocess round trips, real models). ``python -m pytest --full`` runs
everything, as ``.ci/run`` does. An explicit ``-m EXPR`` chooses for itself (``-m slow``: only the slow ones).
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile

import pytest

from coneqsa.dataset.block_cache import CACHE_ENV


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption("--full", action="store_true", default=False,
                     help="run the full suite (as CI does), with the tests marked slow")


_LEFT_OUT = pytest.StashKey[int]()
_BLOCKS_DIR = pytest.StashKey[str]()  # the session's generated-block cache, made by the controlling process


def pytest_configure(config: pytest.Config) -> None:
    """One folder of generated blocks for the whole session (xdist workers and the ``coneqsa`` subprocesses
    inherit it through the environment): a block of 40 houses is built once per run, not once per process.
    A folder the user set is used as it is; the session's own is removed at the end."""
    if os.environ.get(CACHE_ENV) or os.environ.get("PYTEST_XDIST_WORKER"):
        return
    config.stash[_BLOCKS_DIR] = os.environ[CACHE_ENV] = tempfile.mkdtemp(prefix="coneqsa-blocks-")


def pytest_unconfigure(config: pytest.Config) -> None:
    folder = config.stash.get(_BLOCKS_DIR, None)
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop(CACHE_ENV, None)  # how many slow tests the fast suite left out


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


@pytest.fixture
def fresh_blocks(monkeypatch: pytest.MonkeyPatch) -> None:
    """Datasets generated from scratch in this test: no block kept in memory or on disk is reused (for the
    tests of generation itself)."""
    from coneqsa.dataset import generator

    monkeypatch.delenv(CACHE_ENV, raising=False)
    monkeypatch.setattr(generator, "_BLOCKS", _Forgetful())


class _Forgetful:
    """A memo that keeps nothing: every call of the generator builds its blocks."""

    size = 1

    def get(self, key: object) -> None:
        return None

    def put(self, key: object, value: object) -> object:
        return value

    def clear(self) -> None:
        pass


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
