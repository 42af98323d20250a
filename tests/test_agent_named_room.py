"""The agent on a question that names a room, and on one it cannot ground (issues 11 item 7, 10 item 3).

A hand-made house: a hallway with the kitchen's door a metre from the start, and three other rooms.
The world's noise is seeded by the scene's content and the run's seed, never by a name: running one
scenario under many seeds measures how much its result depends on the noise stream alone, and running
it under many id strings must change nothing.
"""

from __future__ import annotations

import statistics

import pytest

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.memory.agent_map import AgentMap
from coneqsa.methods import method
from coneqsa.modules.exploration import Explorer
from coneqsa.protocol import StepTaken, decode
from coneqsa.protocol.evidence import EvidenceSnapshot, FrontierView, MapSummary, QuestionView, TrackView
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.sim.examples import kitchen_house
from coneqsa.types import Pose

IDS = [f"house-{i:03d}" for i in range(20)]
SEEDS = list(range(20))
YES_NO = ("Yes", "No", DUMMY_CHOICE, DUMMY_CHOICE)


def _scenario(sid: str, text: str, max_steps: int = 25) -> Scenario:
    q = Question(id="q1", text=text, choices=YES_NO, answer="A", urgency=0.9, arrival_s=0.0, category="state")
    return Scenario(id=sid, scene=kitchen_house(), max_steps=max_steps, init_pose=InitPose(x=1.5, y=1.0, yaw=0.0),
                    questions=(q,))


@pytest.fixture(scope="module")
def stove_runs():
    kit = Toolkit()
    spec = kitchen_house()
    out = {}
    for seed in SEEDS:
        r = run_scenario(_scenario("house-000", "Did someone leave the stove on in the kitchen?"), method("coneqsa"),
                         toolkit=kit, seed=seed)
        steps = [e for e in r.events if isinstance(e, StepTaken)]
        # The rooms the agent stood in, read from the true scene: evaluation only, never the agent's input.
        toured = {room.id for e in steps if (room := spec.room_at(e.pose[0], e.pose[1])) is not None}
        out[seed] = (len(steps), toured)
    return out


@pytest.mark.slow
def test_the_kitchen_next_to_the_start_is_searched_before_the_rest_of_the_house(stove_runs):
    """The stove question names the kitchen, whose door is a metre from the start: in most noise
    streams the agent answers without entering any other room. It cannot in all: when the stove and
    the fridge are both missed in every view (persistent misses), nothing seen through the door says
    "kitchen", and the kitchen is only known once the agent stands in it."""
    kitchen_only = [s for s, (_, toured) in stove_runs.items() if toured <= {"hall", "kitchen"}]
    assert len(kitchen_only) > len(SEEDS) / 2, {s: sorted(t) for s, (_, t) in stove_runs.items()}


def test_most_noise_streams_need_only_the_few_steps_the_kitchen_needs(stove_runs):
    """Once the named room is explored the agent stops (nothing elsewhere answers a question about the
    kitchen): a run that never left the hall and the kitchen ends confident or with the kitchen explored,
    never on the budget, and the median run takes at most half the budget (the old agent's took 19.5 of
    its 25 steps). Since the map's room segments (docs/design.md §5a) the kitchen's own frontiers count
    as the kitchen's, so "explored" takes a few more looks into its corners than it did."""
    steps = [n for n, _ in stove_runs.values()]
    assert statistics.median(steps) <= 25 / 2, steps
    kitchen_only = [n for n, toured in stove_runs.values() if toured <= {"hall", "kitchen"}]
    assert kitchen_only and max(kitchen_only) < 25, stove_runs


def test_renaming_the_scenario_or_its_scene_changes_nothing():
    """The id strings of a scenario and its scene are names, not seeds: the episode is the same under
    every name (the old world drew its noise from the id, so one question took 2 to 25 steps)."""
    kit = Toolkit()
    text = "Did someone leave the stove on in the kitchen?"

    def trace(sid: str, scene_id: str) -> list[tuple]:
        sc = _scenario(sid, text).model_copy(update={"scene": kitchen_house().model_copy(update={"id": scene_id})})
        events = run_scenario(sc, method("coneqsa"), toolkit=kit, seed=3).events
        return [(e.type, getattr(e, "pose", None), getattr(e, "answer", None), getattr(e, "confidence", None))
                for e in events]

    base = trace("house-000", "kitchen-house")
    for i in range(1, 6):
        assert trace(f"renamed-{i}", f"scene-{i}") == base


def test_an_ungrounded_question_stops_within_a_step_and_says_why():
    """"Is the flux capacitor charged?" names nothing in the catalog: the old agent spent all 25 steps."""
    r = run_scenario(_scenario("flux", "Is the flux capacitor charged?"), method("coneqsa"), toolkit=Toolkit())
    parsed = next(e for e in r.events if e.type == "question_parsed")
    assert parsed.grounded is False
    assert sum(isinstance(e, StepTaken) for e in r.events) <= 2
    stops = [e for e in r.events if e.type == "stop_checked" and e.stop]
    assert stops and "ungrounded" in stops[-1].reason
    assert [e.qid for e in r.events if e.type == "answered"] == ["q1"]


def test_a_grounded_question_stops_with_a_reason_too(stove_runs):
    r = run_scenario(_scenario("house-000", "Did someone leave the stove on in the kitchen?"), method("coneqsa"),
                     toolkit=Toolkit())
    assert next(e for e in r.events if e.type == "question_parsed").grounded is True
    stop = [e for e in r.events if e.type == "stop_checked" and e.stop][-1]
    assert stop.reason  # confident, explored or budget: never silent


def test_old_log_lines_without_the_new_fields_still_decode():
    parsed = decode({"type": "question_parsed", "t": 0.0, "qid": "q1", "urgency": 0.5, "scope": "local",
                     "kind": "state"})
    checked = decode({"type": "stop_checked", "t": 1.0, "qid": "q1", "confidence": 0.2, "stop": False})
    assert parsed.grounded is True and checked.reason == ""


# ------------------------------------------------------------------------------- explorer units
def _q(room: str | None) -> QuestionView:
    return QuestionView(qid="q1", text="Is the stove on?", choices=YES_NO, kind="state", object="stove",
                        room=room, room_type=room, attribute="on", targets=("stove",))


def _frontier(room: str) -> FrontierView:
    return FrontierView(centroid=(2.0, 4.0), gain_m2=2.0, cell=(10, 10), room=room, probe_rooms=(room,))


def test_a_named_room_with_no_frontier_left_ends_the_search():
    e = Explorer()
    other = (_frontier("bedroom"),)
    seen = EvidenceSnapshot(qid="q1", memory_version=1, views_per_room={"kitchen": 3, "bedroom": 2},
                            map=MapSummary(rooms_seen=("bedroom", "kitchen"), frontiers=other))
    assert e._room_done(_q("kitchen"), other, seen)
    # Still a frontier in the kitchen, too few views inside it, or no room named: keep going.
    assert not e._room_done(_q("kitchen"), (_frontier("kitchen"),), seen)
    few = seen.model_copy(update={"views_per_room": {"kitchen": 1}})
    assert not e._room_done(_q("kitchen"), other, few)
    assert not e._room_done(_q(None), other, seen)
    e.next_target(_q("kitchen"), Pose(0.0, 0.0), AgentMap(origin=(-20.0, -20.0)), other, seen, SymbolicReasoner())
    assert "kitchen" in e.done_reason


def test_a_look_alike_of_the_object_is_approached_for_a_room_named_question():
    """An "oven" where the kitchen's stove should be may be the stove read from afar: go and look."""
    amap = AgentMap(origin=(-20.0, -20.0))
    oven = TrackView(track_id=7, label="oven", confidence=0.8, position=(3.0, 0.0, 0.5), room="kitchen", n_views=1)
    ev = EvidenceSnapshot(qid="q1", memory_version=1, tracks=(oven,))
    e = Explorer()
    # With no free cell mapped there is nowhere to look from: the track is given up, not looped on.
    assert e._approach(_q("kitchen"), Pose(0.0, 0.0), amap, (), ev) is None
    assert 7 in e.approached
    # Without a named room the look-alike is not the question's object.
    e2 = Explorer()
    assert e2._approach(_q(None), Pose(0.0, 0.0), amap, (), ev) is None and 7 not in e2.approached
