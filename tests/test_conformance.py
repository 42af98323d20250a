"""The built-in backends pass the conformance checks every backend must pass; a broken one fails them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from coneqsa.envs.checker import ConformanceError, check_annotator, check_environment
from coneqsa.perception.simulated import NullAnnotator, SimulatedAnnotator
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.scenegen import generate_scene
from coneqsa.types import Pose


@pytest.fixture(scope="module")
def world():
    spec = generate_scene(5)
    grid = NavGrid.from_scene(spec)
    rng = np.random.default_rng(0)
    rows, cols = np.nonzero(grid.labels == 0)  # the largest connected free region
    picks = rng.choice(len(rows), size=9, replace=False)
    poses = [Pose(*grid.cell_to_world(int(rows[i]), int(cols[i])), float(rng.uniform(-3, 3))) for i in picks]
    return spec, poses[0], poses[1:]


def test_household_env_conforms(world):
    spec, start, targets = world
    check_environment(HouseholdEnv(), spec, start, targets, n_objects=len(spec.objects))


def test_annotators_conform(world):
    spec, start, targets = world
    env = HouseholdEnv()
    obs = [env.reset(spec, start, seed=0)] + [env.step(t) for t in targets]
    check_annotator(SimulatedAnnotator(spec, seed=1), obs, seed=1)
    check_annotator(NullAnnotator(), obs)


class _Teleporting(HouseholdEnv):
    """Breaks the contract: ignores max_step_m by jumping straight to the target."""

    def step(self, target: Pose):
        obs = super().step(target)
        self._pose = Pose(target.x, target.y, target.yaw)
        return dataclasses.replace(obs, pose=self._pose)


def test_a_teleporting_environment_fails(world):
    spec, start, targets = world
    far = max(targets, key=start.distance_to)
    assert start.distance_to(far) > 3.0
    with pytest.raises(ConformanceError, match="max_step_m"):
        check_environment(_Teleporting(), spec, start, [far], n_objects=len(spec.objects))


class _Noisy(SimulatedAnnotator):
    """Breaks the contract: ignores its seed."""

    def reset(self, *, seed=None):
        super().reset(seed=None if seed is None else int(np.random.SeedSequence().entropy % 2**31))


def test_an_annotator_that_ignores_its_seed_fails(world):
    spec, start, targets = world
    env = HouseholdEnv()
    obs = [env.reset(spec, start, seed=0)] + [env.step(t) for t in targets]
    with pytest.raises(ConformanceError):
        check_annotator(_Noisy(spec, seed=1), obs, seed=1)
