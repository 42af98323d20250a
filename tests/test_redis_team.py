"""A team on the services (issue 21): one Body service per robot, lockstep equal to embedded, a killed body.

`coneqsa serve all --robots 2` starts a service per role and one body per robot (``body``, ``body1``);
the lockstep coordinator runs a team of two as the embedded runtime does, byte for byte, and a robot's
body killed with -9 mid-episode is restarted, replays its log, and the episode ends equal: no question
lost, none answered twice.
"""

from __future__ import annotations

import os
import re
import signal
import threading
import time

import pytest

if os.environ.get("CONEQSA_REQUIRE_REDIS") != "1":
    pytest.importorskip("redis", reason="the redis extra is not installed")

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.methods import MethodError, resolve
from coneqsa.protocol.codec import to_line
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.runtime.redis import Keys, connect
from coneqsa.runtime.redis._episodes import run_roles, subscriptions
from coneqsa.runtime.redis.lockstep import new_run, run_episode
from coneqsa.runtime.redis.testing import LocalRedis, ServeAll
from coneqsa.sim.examples import kitchen_house

pytestmark = pytest.mark.slow  # Redis services in subprocesses


@pytest.fixture(scope="module")
def server(tmp_path_factory, redis_server_binary):
    srv = LocalRedis(tmp_path_factory.mktemp("redis-team"), appendonly=True).start()
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def services(server, tmp_path_factory):
    with ServeAll.serving(server.url, tmp_path_factory.mktemp("serve-team") / "serve.log", run_roles(2),
                          "--robots", "2") as svc:
        yield svc


@pytest.fixture(scope="module")
def client(server):
    return connect(server.url)


@pytest.fixture(scope="module")
def scenario() -> Scenario:
    """The hand-drawn kitchen house (no generated block to build) with three questions, two of them at once."""
    yes_no = ("Yes", "No", DUMMY_CHOICE, DUMMY_CHOICE)
    qs = (Question(id="q1", text="Is the stove on in the kitchen?", choices=yes_no, answer="A", urgency=0.9,
                   arrival_s=0.0, category="state"),
          Question(id="q2", text="Is there a toilet in the bathroom?", choices=yes_no, answer="A", urgency=0.4,
                   arrival_s=0.0, category="existence"),
          Question(id="q3", text="Is there a bed in the bedroom?", choices=yes_no, answer="A", urgency=0.5,
                   arrival_s=120.0, category="existence"))
    return Scenario(id="house", scene=kitchen_house(), max_steps=20, init_pose=InitPose(x=1.5, y=1.0), questions=qs)


@pytest.fixture(scope="module")
def embedded(scenario):
    return [to_line(e) for e in run_scenario(scenario, resolve("coneqsa").with_robots(2), toolkit=Toolkit()).events]


def test_a_team_has_a_body_service_per_robot():
    assert run_roles(2) == ("memory", "generator", "body", "body1", "parser", "finishing", "pool", "planner",
                            "stopping", "answering")
    assert [r for r, _ in subscriptions(3)][2:5] == ["body", "body1", "body2"]


def test_independent_robots_are_refused_on_the_services_naming_the_field(client, scenario):
    with pytest.raises(MethodError, match=r"allocation\.use"):
        run_episode(client, Keys("coneqsa"), "r0", scenario, resolve("team-independent").with_robots(2))


def test_lockstep_of_a_team_of_two_equals_the_embedded_runtime_byte_for_byte(services, client, scenario, embedded):
    keys = Keys("coneqsa")
    r = run_episode(client, keys, new_run(client, keys), scenario, resolve("coneqsa").with_robots(2), timeout_s=90)
    assert [to_line(e) for e in r.events] == embedded
    assert {e.robot for e in r.events if e.type == "step_taken"} == {0, 1}


def test_kill_9_of_one_robots_body_mid_episode_then_restart_completes_equal(services, client, scenario, embedded):
    keys = Keys("coneqsa")
    run = new_run(client, keys)
    episode = f"{scenario.id}/coneqsa"
    out: dict = {}
    th = threading.Thread(target=lambda: out.update(r=run_episode(
        client, keys, run, scenario, resolve("coneqsa").with_robots(2), timeout_s=90)))
    th.start()
    log_key = keys.log(run, episode, "body1")
    deadline = time.monotonic() + 60
    while client.xlen(log_key) < 3 and time.monotonic() < deadline:
        time.sleep(0.005)
    victim = services.pid("body1")
    os.kill(victim, signal.SIGKILL)
    assert th.is_alive(), "the episode ended before the kill: not mid-episode"
    services.wait_serving("body1", not_pid=victim)  # `serve all` restarts it
    th.join(timeout=150)
    assert "r" in out, "the episode did not complete after the restart"
    lines = [to_line(e) for e in out["r"].events]
    assert lines == embedded
    answered = [e.qid for e in out["r"].events if e.type == "answered"]
    assert sorted(answered) == sorted(q.id for q in scenario.questions)  # none lost, none answered twice
    replays = re.findall(rf"^body1: replayed (\d+) input\(s\) of \S*:run:{run}:log:", services.log.read_text(), re.M)
    assert replays and int(replays[0]) >= 3  # the new body rebuilt its robot's state from its log
