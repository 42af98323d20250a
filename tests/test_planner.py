"""The Planner's bookkeeping: dead ends are remembered in Group Memory and stop being targets."""

from __future__ import annotations

import math

from coneqsa.memory.group_memory import GroupMemory
from coneqsa.methods import AgentConfig
from coneqsa.modules.planner import Planner
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.types import Pose


def _planner() -> Planner:
    return Planner(SymbolicReasoner(), GroupMemory(), AgentConfig())


def test_a_frontier_reached_without_opening_becomes_a_dead_end():
    p = _planner()
    p._last_target = (2.0, 1.0)
    p.note_moved(Pose(0.0, 1.0), Pose(1.9, 1.05))  # stood within 0.3 m of it
    assert p.memory.near_dead_end((2.0, 1.0)) and p.memory.near_dead_end((2.1, 1.1))
    assert not p.memory.near_dead_end((2.5, 1.0))
    assert p._is_blocked((2.0, 1.0))


def test_a_step_that_moves_towards_the_target_is_not_a_dead_end():
    p = _planner()
    p._last_target = (5.0, 1.0)
    p.note_moved(Pose(0.0, 1.0), Pose(3.0, 1.0))
    assert p.memory.dead_ends == []


def test_a_step_that_neither_moves_nor_turns_marks_the_target_unreachable():
    p = _planner()
    p._last_target = (5.0, 1.0)
    p.note_moved(Pose(0.0, 1.0, 0.5), Pose(0.0, 1.0, 0.5))
    assert p.memory.near_dead_end((5.0, 1.0))


def test_dead_ends_are_forgotten_with_the_memory():
    p = _planner()
    p.memory.dead_ends.append((1.0, 1.0))
    p.reset()  # a new question keeps what memory knows
    assert p.memory.near_dead_end((1.0, 1.0))
    p.memory.reset()  # a fresh memory (the Explore-EQA baseline) starts without them
    assert not p.memory.near_dead_end((1.0, 1.0))


def test_look_around_turns_in_place():
    t = _planner().look_around(Pose(1.0, 2.0, 0.25))
    assert (t.pose.x, t.pose.y) == (1.0, 2.0)
    assert math.isclose(t.pose.yaw, 0.25 + math.pi)
