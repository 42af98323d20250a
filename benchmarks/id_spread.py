"""Steps for the same urgent kitchen question under 20 scenario id strings, then under 20 noise seeds
(issue 11, item 7).

The world's noise is seeded by the scene's content and the run's seed (``runtime/embedded.py:episode_seed``),
never by a name, so the first spread should be nil; the second shows how much one scenario's result swings
with the perception noise alone. The house is hand-made: a hallway with the kitchen's door next to the start,
and three other rooms. Prints the steps per id and per seed, and min/median/max of each. Run it on two
checkouts to compare (``python benchmarks/id_spread.py``).
"""

from __future__ import annotations

import argparse
import statistics

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.methods import method
from coneqsa.protocol import StepTaken
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec

__all__ = ["kitchen_house", "steps_by_id", "stove_scenario"]


def _obj(oid: str, cat: str, room: str, xy: tuple[float, float], size: tuple[float, float], h: float,
         **kw: str) -> ObjectSpec:
    return ObjectSpec(id=oid, category=cat, room=room, position=xy, size=size, height=h, **kw)


def kitchen_house(stove_on: bool = True) -> SceneSpec:
    """Hallway (0-10 x 0-2) with the kitchen's door 1 m from the start; a living room, bedroom and bathroom."""
    rooms = (
        RoomSpec(id="hall", type="hallway", name="hallway", rect=(0.0, 0.0, 10.0, 2.0)),
        RoomSpec(id="kitchen", type="kitchen", name="kitchen", rect=(0.0, 2.0, 4.0, 6.0)),
        RoomSpec(id="living", type="living room", name="living room", rect=(4.0, 2.0, 10.0, 6.0)),
        RoomSpec(id="bed", type="bedroom", name="bedroom", rect=(0.0, -4.0, 5.0, 0.0)),
        RoomSpec(id="bath", type="bathroom", name="bathroom", rect=(5.0, -4.0, 10.0, 0.0)),
    )
    doors = (
        DoorSpec(id="d1", rooms=("hall", "kitchen"), center=(1.5, 2.0)),
        DoorSpec(id="d2", rooms=("hall", "living"), center=(8.5, 2.0)),
        DoorSpec(id="d3", rooms=("hall", "bed"), center=(3.0, 0.0)),
        DoorSpec(id="d4", rooms=("hall", "bath"), center=(7.0, 0.0)),
    )
    objects = (
        _obj("stove", "stove", "kitchen", (0.5, 5.0), (0.75, 0.65), 0.9, state="on" if stove_on else "off"),
        _obj("fridge", "refrigerator", "kitchen", (3.5, 5.5), (0.8, 0.7), 1.8),
        _obj("sink", "sink", "kitchen", (2.5, 5.6), (0.6, 0.5), 0.9),
        _obj("sofa", "sofa", "living", (7.0, 5.4), (2.0, 0.9), 0.85),
        _obj("bed1", "bed", "bed", (1.5, -3.0), (1.6, 2.0), 0.6),
        _obj("toilet", "toilet", "bath", (9.5, -3.5), (0.4, 0.7), 0.8),
    )
    return SceneSpec(id="kitchen-house", rooms=rooms, doors=doors, objects=objects)


def stove_scenario(sid: str, stove_on: bool = True, max_steps: int = 25) -> Scenario:
    """The urgent "Did someone leave the stove on in the kitchen?" at t=0, starting by the kitchen door
    facing down the hallway (away from the kitchen)."""
    q = Question(id="q1", text="Did someone leave the stove on in the kitchen?",
                 choices=("Yes", "No", DUMMY_CHOICE, DUMMY_CHOICE), answer="A" if stove_on else "B",
                 urgency=0.9, arrival_s=0.0, category="state")
    return Scenario(id=sid, scene=kitchen_house(stove_on), max_steps=max_steps,
                    init_pose=InitPose(x=1.5, y=1.0, yaw=0.0), questions=(q,))


def steps_by_id(ids: list[str], method_name: str = "coneqsa", kit: Toolkit | None = None,
                seeds: list[int] | None = None) -> dict[str, tuple[int, bool]]:
    """Steps the agent took on the stove scenario under each id string (or, with ``seeds``, under the first
    id and each run seed), and whether it answered right."""
    kit = kit or Toolkit()
    runs = [(sid, 0) for sid in ids] if seeds is None else [(ids[0], s) for s in seeds]
    out = {}
    for sid, seed in runs:
        r = run_scenario(stove_scenario(sid), method(method_name), toolkit=kit, seed=seed)
        answer = next(e.answer for e in r.events if e.type == "answered")
        out[sid if seeds is None else f"seed {seed}"] = (sum(isinstance(e, StepTaken) for e in r.events),
                                                          answer == "A")
    return out


def _print_spread(what: str, steps: dict[str, tuple[int, bool]]) -> None:
    for key, (n, right) in steps.items():
        print(f"{key}\t{n}\t{'right' if right else 'wrong'}")
    vals = sorted(n for n, _ in steps.values())
    n_right = sum(right for _, right in steps.values())
    print(f"steps over {len(vals)} {what}: min {vals[0]}  median {statistics.median(vals):g}  max {vals[-1]}"
          f"  ({n_right} answered right)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ids", type=int, default=20)
    ap.add_argument("--method", default="coneqsa")
    args = ap.parse_args()
    ids = [f"house-{i:03d}" for i in range(args.ids)]
    kit = Toolkit()
    _print_spread("id strings", steps_by_id(ids, args.method, kit))
    _print_spread("noise seeds", steps_by_id(ids, args.method, kit, seeds=list(range(args.ids))))


if __name__ == "__main__":
    main()
