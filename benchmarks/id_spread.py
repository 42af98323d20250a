"""Steps for the same urgent kitchen question under 20 scenario id strings, then under 20 noise seeds
(issue 11, item 7).

The world's noise is seeded by the scene's content and the run's seed (``runtime/embedded.py:episode_seed``),
never by a name, so the first spread should be nil; the second shows how much one scenario's result swings
with the perception noise alone. The house is ``sim/examples.py:kitchen_house``: a hallway with the
kitchen's door next to the start, and three other rooms. Prints the steps per id and per seed, and
min/median/max of each. Run it on two checkouts to compare (``python benchmarks/id_spread.py``).
"""

from __future__ import annotations

import argparse
import statistics

from coneqsa.dataset.schema import DUMMY_CHOICE, InitPose, Question, Scenario
from coneqsa.methods import method
from coneqsa.protocol import StepTaken
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.sim.examples import kitchen_house

__all__ = ["steps_by_id", "stove_scenario"]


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
