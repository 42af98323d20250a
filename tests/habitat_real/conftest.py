"""The tests that need a real habitat-sim (issue 20). ``scripts/habitat/real_sim.sh test`` runs them in the
Debian 13 root that script makes, where habitat-sim 0.2.2 renders on the CPU; elsewhere they are skipped,
with the reason, unless ``CONEQSA_REQUIRE_HABITAT=1`` (the script sets it), which makes a missing
habitat_sim an error instead."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

HAVE_HABITAT = importlib.util.find_spec("habitat_sim") is not None
_HERE = Path(__file__).parent


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    ours = [item for item in items if _HERE in Path(str(item.path)).parents]
    if HAVE_HABITAT or not ours:
        return
    if os.environ.get("CONEQSA_REQUIRE_HABITAT") == "1":
        raise pytest.UsageError("CONEQSA_REQUIRE_HABITAT=1 but habitat_sim does not import here")
    skip = pytest.mark.skip(reason="habitat_sim does not import: scripts/habitat/real_sim.sh test runs these")
    for item in ours:
        item.add_marker(skip)
