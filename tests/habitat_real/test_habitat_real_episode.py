"""Whole episodes in a real habitat-sim (issue 20): the Body moves on habitat-sim's navmesh, the Planner's
map is built from Habitat's depth, the simulated annotator labels what Habitat's camera shows; and
``coneqsa bench --env habitat`` on a dataset of built-in houses."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from coneqsa import question_results, summarize
from coneqsa.config.models import ConeqsaConfig, EnvironmentSettings
from coneqsa.dataset.io import save_dataset
from coneqsa.dataset.schema import DUMMY_CHOICE, Dataset, InitPose, Question, Scenario
from coneqsa.envs.habitat import HabitatEnv
from coneqsa.methods import method
from coneqsa.protocol import StepTaken
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.sim.examples import kitchen_house
from coneqsa.sim.navgrid import NavGrid
from coneqsa.types import CameraIntrinsics

YES_NO = ("Yes", "No", DUMMY_CHOICE, DUMMY_CHOICE)


def _scenario() -> Scenario:
    questions = (
        Question(id="q1", text="Did someone leave the stove on in the kitchen?", choices=YES_NO, answer="A",
                 urgency=0.9, arrival_s=0.0, category="state"),
        Question(id="q2", text="Is there a sofa in the living room?", choices=YES_NO, answer="A", urgency=0.3,
                 arrival_s=0.0, category="existence"),
        Question(id="q3", text="Is there a toilet in the bathroom?", choices=YES_NO, answer="A", urgency=0.5,
                 arrival_s=120.0, category="existence"),
    )
    return Scenario(id="kitchen-house", scene=kitchen_house(), max_steps=20,
                    init_pose=InitPose(x=1.5, y=1.0, yaw=0.0), questions=questions)


def _habitat_config() -> ConeqsaConfig:
    k = CameraIntrinsics()
    return ConeqsaConfig(environment=EnvironmentSettings(kind="habitat", width=k.width, height=k.height,
                                                         hfov_deg=k.hfov_deg, camera_height_m=k.height_m,
                                                         tilt_deg=0.0))


@pytest.fixture(scope="module")
def kit(tmp_path_factory: pytest.TempPathFactory):
    toolkit = Toolkit(_habitat_config())
    assert isinstance(toolkit.env, HabitatEnv)
    # exports into this test's folder, not the user's cache
    toolkit.env.settings = dataclasses.replace(toolkit.env.settings, export_dir=tmp_path_factory.mktemp("scenes"))
    yield toolkit
    toolkit.env.close()


@pytest.mark.parametrize("name", ["coneqsa", "explore-eqa"])
def test_a_whole_episode_runs_on_habitat(kit: Toolkit, name: str) -> None:
    scenario = _scenario()
    result = run_scenario(scenario, method(name), toolkit=kit, seed=0)
    steps = [e for e in result.events if isinstance(e, StepTaken)]
    rows = question_results(list(result.events))
    assert {r.qid for r in rows} == {"q1", "q2", "q3"} and all(r.answer is not None for r in rows)
    assert steps, "the agent never moved"
    grid = NavGrid.from_scene(kitchen_house(), robot_radius=0.1)
    assert all(grid.is_free(e.pose[0], e.pose[1]) for e in steps)  # the navmesh kept it off walls and furniture
    summary = summarize(rows)
    assert summary.n_questions == 3 and all(math.isfinite(v) for v in (summary.acc, summary.ns, summary.nuwl_exact))


def test_bench_env_habitat_writes_the_summary_of_both_methods(tmp_path: Path) -> None:
    data = tmp_path / "kitchen.json"
    save_dataset(Dataset(name="kitchen", split="test", scenarios=(_scenario(),)), data)
    out = tmp_path / "bench"
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache")}
    r = subprocess.run([sys.executable, "-m", "coneqsa.cli", "-q", "bench", "--env", "habitat", "--dataset", str(data),
                        "--methods", "coneqsa,explore-eqa", "--out", str(out), "--format", "json"],
                       capture_output=True, text=True, timeout=600, env={**_environ(), **env})
    assert r.returncode == 0, r.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary) == {"coneqsa", "explore-eqa"} and all(s["n_questions"] == 3 for s in summary.values())
    assert json.loads((out / "manifest.json").read_text())["backends"]["environment"] == "habitat"
    assert list((tmp_path / "cache" / "coneqsa" / "habitat-scenes").glob("kitchen-house-*/kitchen-house.navmesh"))


def _environ() -> dict[str, str]:
    return dict(os.environ)
