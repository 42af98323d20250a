"""The Planner's bookkeeping: dead ends are the Planner's own, stop being targets, and go with the map."""

from __future__ import annotations

import math

from coneqsa.modules.exploration import Explorer, near_any
from coneqsa.types import Pose


def _explorer() -> Explorer:
    return Explorer()


def test_a_frontier_reached_without_opening_becomes_a_dead_end():
    e = _explorer()
    e.last_target = (2.0, 1.0)
    dead = e.reached_or_stuck(Pose(0.0, 1.0), Pose(1.9, 1.05))  # stood within 0.3 m of it
    assert dead == (2.0, 1.0)
    assert near_any((2.1, 1.1), [dead]) and not near_any((2.5, 1.0), [dead])


def test_a_step_that_moves_towards_the_target_is_not_a_dead_end():
    e = _explorer()
    e.last_target = (5.0, 1.0)
    assert e.reached_or_stuck(Pose(0.0, 1.0), Pose(3.0, 1.0)) is None


def test_a_step_that_neither_moves_nor_turns_marks_the_target_unreachable():
    e = _explorer()
    e.last_target = (5.0, 1.0)
    assert e.reached_or_stuck(Pose(0.0, 1.0, 0.5), Pose(0.0, 1.0, 0.5)) == (5.0, 1.0)


def test_a_new_question_forgets_the_navigation_state():
    e = _explorer()
    e.last_target, e.committed = (1.0, 1.0), ("q1", (1.0, 1.0))
    e.approached.add(3)
    e.reset()
    assert e.state() == ((), None, None, (), (), 0, "")


def test_look_around_turns_in_place():
    t = Explorer.look_around(Pose(1.0, 2.0, 0.25))
    assert (t.pose.x, t.pose.y) == (1.0, 2.0)
    assert math.isclose(t.pose.yaw, 0.25 + math.pi)
