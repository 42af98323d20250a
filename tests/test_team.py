"""A team of robots (issue 21): one clock, one Group Memory and Question Pool, the allocation, its baselines."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.errors import ConEQsAError, DatasetError, ImplementationError, MessageError
from coneqsa.methods import MethodError, resolve
from coneqsa.metrics import question_results
from coneqsa.modules.allocation import (
    AllocationView,
    AssignmentAllocation,
    Candidate,
    Decision,
    NearestAllocation,
    RobotView,
    check_decision,
    round_robin,
)
from coneqsa.modules.team import CLAIM_RADIUS_M
from coneqsa.protocol import dump_event
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.runtime.team import team_start
from coneqsa.sim.examples import kitchen_house
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.navgrid import NavGrid

YES_NO = ("Yes", "No", DUMMY_CHOICE, DUMMY_CHOICE)
ROOMS = ("kitchen", "living room", "bedroom", "bathroom", DUMMY_CHOICE)


def _questions() -> tuple[Question, ...]:
    """Five questions about the kitchen house: three at once, two follow-ups (as CAEQs deals them)."""
    return (
        Question(id="q1", text="Is the stove on in the kitchen?", choices=YES_NO, answer="A", urgency=0.9,
                 arrival_s=0.0, category="state"),
        Question(id="q2", text="Where is the sofa?", choices=(*ROOMS[:3], DUMMY_CHOICE), answer="B", urgency=0.2,
                 arrival_s=0.0, category="location"),
        Question(id="q3", text="Is there a toilet in the bathroom?", choices=YES_NO, answer="A", urgency=0.4,
                 arrival_s=0.0, category="existence"),
        Question(id="q4", text="Is there a bed in the bedroom?", choices=YES_NO, answer="A", urgency=0.5,
                 arrival_s=120.0, category="existence"),
        Question(id="q5", text="Is there a refrigerator in the kitchen?", choices=YES_NO, answer="A", urgency=0.3,
                 arrival_s=240.0, category="existence"),
    )


def _scenario(**update) -> Scenario:
    sc = Scenario(id="house", scene=kitchen_house(), max_steps=20, init_pose=InitPose(x=1.5, y=1.0, yaw=0.0),
                  questions=_questions())
    return sc.model_copy(update=update)


@pytest.fixture(scope="module")
def kit() -> Toolkit:
    return Toolkit()


@pytest.fixture(scope="module")
def teams(kit):
    """The kitchen house's episode under each team method and size (seed 0)."""
    out = {}
    for name in ("coneqsa", "team-nearest", "team-independent"):
        for n in (1, 2, 3):
            out[(name, n)] = run_scenario(_scenario(), resolve(name).with_robots(n), toolkit=kit)
    return out


# ------------------------------------------------------------------------------------------ the method value
def test_a_single_robot_never_asks_its_allocation():
    """At N = 1 the team baselines are coneqsa by construction (the bench runs them once)."""
    one = resolve("coneqsa")
    assert all(resolve(m).same_agent(one) for m in ("team-nearest", "team-independent"))
    two = one.with_robots(2)
    assert not resolve("team-nearest").with_robots(2).same_agent(two)


@pytest.mark.parametrize("robots", [0, -1, 9, 1000])
def test_a_team_size_out_of_range_is_refused_naming_the_field_and_the_limit(robots):
    with pytest.raises(MethodError, match=r"agent\.robots: must be 1 to 8 robots"):
        resolve("coneqsa").with_robots(robots)


def test_a_method_that_clears_memory_for_each_question_cannot_be_a_team():
    with pytest.raises(MethodError, match=r"planner\.shared_memory"):
        resolve("explore-eqa").with_robots(2)


# -------------------------------------------------------------------------------------------- allocation
def _view(steps: dict, questions: tuple[Candidate, ...], robots: tuple[RobotView, ...], **kw) -> AllocationView:
    return AllocationView(robots, questions, steps, **kw)


def test_the_assignment_gives_the_urgent_question_to_the_robot_nearer_to_it():
    qs = (Candidate("urgent", 3.0, 0.0), Candidate("mild", 0.5, 0.0))
    robots = (RobotView(0, (0.0, 0.0)), RobotView(1, (9.0, 0.0)))
    steps = {(0, "urgent"): 8.0, (1, "urgent"): 1.0, (0, "mild"): 1.0, (1, "mild"): 8.0}
    d = AssignmentAllocation().allocate(_view(steps, qs, robots))
    assert dict(d.assignments) == {0: "mild", 1: "urgent"}
    assert "urgent" in d.reasons[1] and "1.0 expected steps" in d.reasons[1]


def test_with_one_robot_free_the_assignment_takes_the_higher_rate_of_urgency_per_step():
    """Smith's rule: a slightly less urgent question right here beats an urgent one far away."""
    qs = (Candidate("far", 1.0, 0.0), Candidate("near", 0.8, 0.0))
    robots = (RobotView(0, (0.0, 0.0)),)
    steps = {(0, "far"): 20.0, (0, "near"): 1.0}
    assert dict(AssignmentAllocation().allocate(_view(steps, qs, robots)).assignments) == {0: "near"}
    steps = {(0, "far"): 1.0, (0, "near"): 1.0}
    assert dict(AssignmentAllocation().allocate(_view(steps, qs, robots)).assignments) == {0: "far"}


def test_a_robot_keeps_its_question_unless_another_is_worth_the_preemption_margin_more():
    robots = (RobotView(0, (0.0, 0.0), current="mine"),)
    steps = {(0, "mine"): 2.0, (0, "other"): 2.0}
    close = (Candidate("mine", 1.0, 0.0), Candidate("other", 1.2, 0.0))
    assert dict(AssignmentAllocation().allocate(_view(steps, close, robots, margin=0.25)).assignments) == {0: "mine"}
    far = (Candidate("mine", 1.0, 0.0), Candidate("other", 1.3, 0.0))
    assert dict(AssignmentAllocation().allocate(_view(steps, far, robots, margin=0.25)).assignments) == {0: "other"}
    assert dict(AssignmentAllocation().allocate(_view(steps, far, robots, preempt=False)).assignments) == {0: "mine"}


def test_first_come_first_served_takes_the_earliest_questions_and_matches_robots_by_steps():
    qs = (Candidate("first", 0.0, 0.0), Candidate("second", 0.0, 10.0), Candidate("third", 9.0, 20.0))
    robots = (RobotView(0, (0.0, 0.0)), RobotView(1, (5.0, 0.0)))
    steps = {(0, "first"): 5.0, (1, "first"): 1.0, (0, "second"): 1.0, (1, "second"): 5.0,
             (0, "third"): 0.0, (1, "third"): 0.0}
    d = AssignmentAllocation().allocate(_view(steps, qs, robots, fifo=True))
    assert dict(d.assignments) == {0: "second", 1: "first"}


def test_nearest_gives_each_next_question_of_the_pool_to_the_nearest_free_robot():
    qs = (Candidate("a", 2.0, 0.0), Candidate("b", 1.0, 0.0))
    robots = (RobotView(0, (0.0, 0.0)), RobotView(1, (5.0, 0.0)))
    steps = {(0, "a"): 3.0, (1, "a"): 1.0, (0, "b"): 1.0, (1, "b"): 0.5}
    assert dict(NearestAllocation().allocate(_view(steps, qs, robots)).assignments) == {1: "a", 0: "b"}


def test_a_decision_off_the_contract_names_the_policy():
    qs = (Candidate("a", 1.0, 0.0),)
    view = _view({}, qs, (RobotView(0, (0.0, 0.0)), RobotView(1, (1.0, 0.0))))
    with pytest.raises(ImplementationError, match="several robots"):
        check_decision("mine", view, Decision({0: "a", 1: "a"}))
    with pytest.raises(ImplementationError, match="does not hold"):
        check_decision("mine", view, Decision({0: "zzz"}))
    with pytest.raises(ImplementationError, match="must return a Decision"):
        check_decision("mine", view, {0: "a"})


def test_round_robin_deals_questions_in_order_of_arrival():
    assert round_robin([0.0, 0.0, 0.0, 120.0, 240.0], 2) == [[0, 2, 4], [1, 3]]
    assert round_robin([240.0, 0.0, 120.0], 3) == [[1], [2], [0]]


# ------------------------------------------------------------------------------------------- start poses
def test_start_poses_come_from_init_poses_or_from_the_seed_on_the_free_space():
    grid = NavGrid.from_scene(kitchen_house())
    sc = _scenario()
    a, b = team_start(sc, 3, seed=7, navgrid=grid), team_start(sc, 3, seed=7, navgrid=grid)
    assert a == b and a.source == "derived"
    assert (a.poses[0].x, a.poses[0].y) == (1.5, 1.0)
    assert all(grid.connected((1.5, 1.0), (p.x, p.y)) for p in a.poses)
    assert team_start(sc, 3, seed=8, navgrid=grid).poses != a.poses
    given = (InitPose(x=1.5, y=1.0), InitPose(x=8.0, y=1.0), InitPose(x=2.0, y=4.0))
    b = team_start(_scenario(init_poses=given), 2, seed=7, navgrid=grid)
    assert b.source == "init_poses" and [(p.x, p.y) for p in b.poses] == [(1.5, 1.0), (8.0, 1.0)]


def test_too_few_or_unreachable_init_poses_are_refused_naming_the_field():
    grid = NavGrid.from_scene(kitchen_house())
    two = (InitPose(x=1.5, y=1.0), InitPose(x=8.0, y=1.0))
    with pytest.raises(DatasetError) as exc:
        team_start(_scenario(init_poses=two), 3, seed=0, navgrid=grid)
    assert [p.field for p in exc.value.problems] == ["init_poses"] and "needs 3" in str(exc.value.problems[0])
    off = (InitPose(x=1.5, y=1.0), InitPose(x=30.0, y=1.0))
    with pytest.raises(DatasetError) as exc:
        team_start(_scenario(init_poses=off), 2, seed=0, navgrid=grid)
    assert [p.field for p in exc.value.problems] == ["init_poses[1]"]


# ---------------------------------------------------------------------------------------------- episodes
def test_a_team_run_is_a_consistent_log_with_every_question_answered_once(teams):
    for (name, n), r in teams.items():
        results = question_results(list(r.events))  # raises on an inconsistent log
        answered = [e.qid for e in r.events if e.type == "answered"]
        assert sorted(answered) == ["q1", "q2", "q3", "q4", "q5"], (name, n)
        assert len(results) == 5
        started = [e for e in r.events if e.type == "team_started"]
        assert len(started) == (0 if n == 1 else 1)
        if n > 1:
            assert len(started[0].robots) == n
            assert {e.robot for e in r.events if e.type == "step_taken"} <= set(range(n))


def test_every_robot_steps_and_the_steps_are_numbered_in_one_sequence(teams):
    for (name, n), r in teams.items():
        steps = [e for e in r.events if e.type == "step_taken"]
        assert [s.step for s in steps] == list(range(1, len(steps) + 1))
        if n > 1:
            assert len({s.robot for s in steps}) >= 2, (name, n)


def test_allocations_are_logged_with_a_reason_for_every_robot(teams):
    for n in (2, 3):
        allocated = [e for e in teams[("coneqsa", n)].events if e.type == "allocated"]
        assert allocated and all(a.policy == "assignment" for a in allocated)
        assert all(x.reason for a in allocated for x in a.assignments)


def test_two_robots_never_walk_to_the_same_place_for_the_same_question(teams):
    for (name, n), r in teams.items():
        steps = [e for e in r.events if e.type == "step_taken"]
        for i, a in enumerate(steps):
            for b in steps[i + 1:]:
                if a.t == b.t and a.qid == b.qid:
                    assert math.dist(a.target, b.target) > CLAIM_RADIUS_M, (name, n, a, b)


def test_one_robot_is_the_single_agent():
    """``with_robots(1)`` is the method itself: the same log, byte for byte."""
    kit = Toolkit()
    a = run_scenario(_scenario(), resolve("coneqsa"), toolkit=kit)
    b = run_scenario(_scenario(), resolve("team-nearest").with_robots(1), toolkit=kit)
    assert [dump_event(e) for e in a.events] == [dump_event(e).replace("team-nearest", "coneqsa") for e in b.events]
    assert not any(e.type in ("team_started", "allocated", "released") for e in a.events)
    assert all('"robot"' not in dump_event(e) for e in a.events)


def test_a_team_episode_is_deterministic(kit, teams):
    again = run_scenario(_scenario(), resolve("coneqsa").with_robots(2), toolkit=kit)
    assert [dump_event(e) for e in again.events] == [dump_event(e) for e in teams[("coneqsa", 2)].events]


def test_independent_robots_serve_their_round_robin_share_alone(teams):
    r = teams[("team-independent", 2)]
    by_robot: dict[int, set[str]] = {}
    for e in r.events:
        if e.type == "step_taken":
            by_robot.setdefault(e.robot, set()).add(e.qid)
    assert by_robot.get(0, set()) <= {"q1", "q3", "q5"} and by_robot.get(1, set()) <= {"q2", "q4"}
    assert r.events[0].type == "scenario_started" and r.events[0].n_questions == 5


def test_independent_robots_beyond_the_questions_stand(kit):
    sc = _scenario()
    sc = sc.model_copy(update={"questions": sc.questions[:2]})
    r = run_scenario(sc, resolve("team-independent").with_robots(4), toolkit=kit)
    assert len(question_results(list(r.events))) == 2
    assert {e.robot for e in r.events if e.type == "step_taken"} <= {0, 1}


def test_init_poses_place_the_team(kit):
    given = (InitPose(x=1.5, y=1.0), InitPose(x=8.0, y=1.0))
    r = run_scenario(_scenario(init_poses=given), resolve("coneqsa").with_robots(2), toolkit=kit)
    (started,) = [e for e in r.events if e.type == "team_started"]
    assert started.source == "init_poses" and [p[:2] for p in started.robots] == [(1.5, 1.0), (8.0, 1.0)]


def test_a_team_needs_the_built_in_simulator():
    class OneAgent(HouseholdEnv):  # an environment with no second agent (Habitat's, say)
        twin = None

    kit = Toolkit()
    kit.env = OneAgent()  # type: ignore[assignment]
    with pytest.raises(ConEQsAError, match=r"agent\.robots"):
        run_scenario(_scenario(), resolve("coneqsa").with_robots(2), toolkit=kit)


# ---------------------------------------------------------------------------------------------- metrics
def _team_log(team: bool, late: bool = False) -> list:
    """Two robots, two questions at 0 s: both robots step for a at 10 s and 20 s (a answered at 20 s), b waits
    until robot 1 steps for it at 30 s. With ``late``, robot 1's step for a ends at 30 s, after a's answer."""
    from coneqsa.protocol import Answered, QuestionArrived, ScenarioStarted, StepTaken, TeamStarted

    ev: list = [ScenarioStarted(t=0.0, scenario="s", method="m", max_steps=10, step_seconds=10.0, n_questions=2)]
    if team:
        ev.append(TeamStarted(t=0.0, robots=((0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), source="derived",
                              allocation="assignment"))
    for q, u in (("a", 0.5), ("b", 1.0)):
        ev.append(QuestionArrived(t=0.0, qid=q, text=q, choices=YES_NO, answer="A", urgency=u, category="state",
                                  max_steps=10))
    n = 0

    def step(t: float, qid: str, robot: int) -> None:
        nonlocal n
        n += 1
        ev.append(StepTaken(t=t, qid=qid, step=n, pose=(0.0, 0.0, 0.0), robot=robot))

    step(10.0, "a", 0)
    step(10.0, "a", 1)
    step(20.0, "a", 0)
    if not late:
        step(20.0, "a", 1)
    ev.append(Answered(t=20.0, qid="a", answer="A"))
    if late:
        step(30.0, "a", 1)  # under way since 20 s: robot 1 started it before the answer
    step(30.0, "b", 0)
    ev.append(Answered(t=30.0, qid="b", answer="A"))
    return ev


def test_a_teams_steps_at_one_moment_count_once_in_nuwl_exact():
    """b waits through the moments 10, 20 and 30 s: three steps of the clock (1/10 each), not the five steps
    the robots took; a waits through 10 and 20 s. NS counts every robot's step."""
    by = {r.qid: r for r in question_results(_team_log(team=True))}
    assert by["b"].nuwl_exact_term == pytest.approx(1.0 * 3 / 10)
    assert by["a"].nuwl_exact_term == pytest.approx(0.5 * 2 / 10)
    assert by["a"].used_steps == 4 and by["a"].ns == pytest.approx(0.4)
    single = {r.qid: r for r in question_results([e for e in _team_log(team=True) if e.type != "team_started"])}
    assert single["b"].nuwl_exact_term == pytest.approx(1.0 * 5 / 10)  # a single agent's reading counts steps


def test_a_step_under_way_when_its_question_is_answered_counts_in_a_team_log_only():
    by = {r.qid: r for r in question_results(_team_log(team=True, late=True))}
    assert by["a"].used_steps == 4
    with pytest.raises(MessageError, match="after it was answered"):
        question_results([e for e in _team_log(team=True, late=True) if e.type != "team_started"])


# ------------------------------------------------------------------------------------ bad input, one line
def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "coneqsa.cli", *args], capture_output=True, text=True, timeout=300)


def _one_line(r: subprocess.CompletedProcess[str], *words: str) -> None:
    lines = [x for x in r.stderr.splitlines() if x.strip()]
    assert r.returncode != 0 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert all(w in lines[0] for w in words), lines[0]


@pytest.mark.parametrize("text", ["0", "-1", "9", "1000", "two", "2,2"])
def test_agents_out_of_range_or_malformed_are_refused_with_the_limit(text):
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.bench.team import parse_agents

    with pytest.raises(ArgumentError, match=r"--agents"):
        parse_agents(text)
    assert parse_agents("1,2,3") == (1, 2, 3)
    with pytest.raises(ArgumentError, match="one team size"):
        parse_agents("1,2", many=False)


@pytest.mark.slow
@pytest.mark.parametrize("agents", ["0", "-1", "9", "1000"])
def test_a_team_size_out_of_range_is_one_line_with_the_limit(agents, tmp_path):
    _one_line(_cli("bench", f"--agents={agents}", "--out", str(tmp_path / "o")), "--agents", "1 to 8")


@pytest.mark.slow
def test_too_few_init_poses_for_the_team_is_one_line_naming_the_field(tmp_path):
    from coneqsa.dataset.io import save_dataset
    from coneqsa.dataset.schema import Dataset

    ds = Dataset(name="team", split="test", scenarios=(_scenario(init_poses=(InitPose(x=1.5, y=1.0),)),))
    save_dataset(ds, tmp_path / "ds.json")
    r = _cli("run", "--dataset", str(tmp_path / "ds.json"), "--method", "coneqsa", "--agents", "2", "--out",
             str(tmp_path / "o"))
    assert r.returncode != 0 and "init_poses" in r.stderr and "needs 2" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_an_init_pose_off_the_free_space_is_named_by_validate(tmp_path):
    from coneqsa.dataset.io import save_dataset
    from coneqsa.dataset.schema import Dataset

    off = (InitPose(x=1.5, y=1.0), InitPose(x=30.0, y=1.0))
    save_dataset(Dataset(name="team", split="test", scenarios=(_scenario(init_poses=off),)), tmp_path / "ds.json")
    r = _cli("validate", str(tmp_path / "ds.json"))
    assert r.returncode == 1 and "init_poses[1]" in r.stderr + r.stdout and "not navigable" in r.stderr + r.stdout


def test_the_parser_waits_for_a_step_only_while_every_robot_moves(kit):
    from coneqsa.modules.parser import ParserModule, RuleDependencies
    from coneqsa.protocol.messages import Moving, QuestionAsked
    from coneqsa.runtime.calls import CallCounter

    mod = ParserModule(CallCounter().parser(kit.parser, RuleDependencies()), robots=2)
    mod.handle(Moving(t=0.0, until=10.0, robot=0, id="e#1"))
    out = mod.handle(QuestionAsked(t=5.0, qid="q1", text="Is the stove on?", choices=YES_NO, id="e#2"))
    assert [m.type for m in out] == ["question_parsed"]  # robot 1 stands: taken in at once
    mod.handle(Moving(t=5.0, until=15.0, robot=1, id="e#3"))
    out = mod.handle(QuestionAsked(t=7.0, qid="q2", text="Is the sofa red?", choices=YES_NO, id="e#4"))
    assert [(m.type, m.t) for m in out] == [("intake_released", 10.0)]  # when the first robot stands again
