"""Speed of the built-in household simulator at 160x120: render, path query, step, step + annotation.

Pinned to one core, timed after a warm-up that compiles the numba kernels. Prints figures only.
Run: ``python benchmarks/sim_speed.py [--steps N] [--seed S] [--hand-built]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time

import numpy as np

from coneqsa.catalog import CATEGORIES
from coneqsa.sim.household import HouseholdEnv
from coneqsa.sim.navgrid import NavGrid
from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec, scene_problems
from coneqsa.types import Pose

_ROOM_TYPES = ("living room", "kitchen", "dining room", "bedroom", "hallway", "office",
               "bedroom", "bathroom", "laundry room")


def _inside(rng: np.random.Generator, lo: float, hi: float, size: float) -> float:
    """A centre keeping an object of ``size`` at least 0.5 m from both ends of ``[lo, hi]`` when it can."""
    if hi - lo <= size + 1.0:
        return (lo + hi) / 2
    return float(rng.uniform(lo + 0.5 + size / 2, hi - 0.5 - size / 2))


def hand_built_house(seed: int) -> SceneSpec:
    """A 15 m x 12 m house: 3 x 3 rooms of 5 m x 4 m, a door between every pair of neighbours, ~60 objects."""
    rng = np.random.default_rng(seed)
    rooms, doors, objects = [], [], []
    for i in range(3):
        for j in range(3):
            k = 3 * i + j
            rooms.append(RoomSpec(id=f"r{k}", type=_ROOM_TYPES[k], name=_ROOM_TYPES[k],
                                  rect=(5.0 * j, 4.0 * i, 5.0 * (j + 1), 4.0 * (i + 1))))
            if j > 0:
                doors.append(DoorSpec(id=f"d{k}w", rooms=(f"r{k - 1}", f"r{k}"),
                                      center=(5.0 * j, 4.0 * i + 2.0)))
            if i > 0:
                doors.append(DoorSpec(id=f"d{k}s", rooms=(f"r{k - 3}", f"r{k}"),
                                      center=(5.0 * j + 2.5, 4.0 * i)))
    for room in rooms:
        floor = sorted(c.name for c in CATEGORIES.values() if c.placement == "floor" and room.type in c.rooms)
        x0, y0, x1, y1 = room.rect
        for n in range(6):
            cat = CATEGORIES[floor[int(rng.integers(len(floor)))]]
            sx, sy, h = cat.size
            cx, cy = _inside(rng, x0, x1, sx), _inside(rng, y0, y1, sy)
            oid = f"{room.id}-o{n}"
            objects.append(ObjectSpec(id=oid, category=cat.name, room=room.id, position=(cx, cy),
                                      size=(sx, sy), height=h))
            if cat.surface:
                objects.append(ObjectSpec(id=f"{oid}-cup", category="cup", room=room.id, position=(cx, cy),
                                          size=(0.1, 0.1), height=0.12, elevation=h, on=oid))
    spec = SceneSpec(id=f"bench-{seed}", seed=seed, rooms=tuple(rooms), doors=tuple(doors),
                     objects=tuple(objects))
    problems = scene_problems(spec)
    if problems:
        raise SystemExit("hand-built scene is invalid:\n" + "\n".join(map(str, problems)))
    return spec


def build_scene(seed: int, hand_built: bool) -> tuple[SceneSpec, str]:
    if not hand_built and importlib.util.find_spec("coneqsa.sim.scenegen") is not None:
        from coneqsa.sim.scenegen import generate_scene

        return generate_scene(seed), "coneqsa.sim.scenegen.generate_scene"
    why = "asked for" if hand_built else "coneqsa.sim.scenegen not found"
    return hand_built_house(seed), f"hand-built 3x3-room house ({why})"


def free_points(grid: NavGrid, rng: np.random.Generator, n: int) -> list[tuple[float, float]]:
    cells = np.argwhere(grid.labels == 0)
    picks = cells[rng.integers(len(cells), size=n)]
    return [grid.cell_to_world(int(r), int(c)) for r, c in picks]


def per_second(n: int, seconds: float) -> str:
    return f"{n / seconds:9.1f} /s  ({1e3 * seconds / n:.3f} ms each)"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--hand-built", action="store_true", help="skip coneqsa.sim.scenegen even if present")
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {0})

    spec, source = build_scene(args.seed, args.hand_built)
    env = HouseholdEnv()
    x0, y0, x1, y1 = spec.bounds
    rng = np.random.default_rng(args.seed)
    grid = NavGrid.from_scene(spec)
    start = free_points(grid, rng, 1)[0]
    env.reset(spec, Pose(*start))
    print(f"scene: {source}; {x1 - x0:.1f} m x {y1 - y0:.1f} m, {len(spec.rooms)} rooms, "
          f"{len(spec.objects)} objects, navigable {env.navgrid.navigable_area_m2:.1f} m2")

    annotator = None
    if importlib.util.find_spec("coneqsa.perception.simulated") is not None:
        from coneqsa.perception.simulated import SimulatedAnnotator

        annotator = SimulatedAnnotator(spec, seed=args.seed)

    targets = [Pose(x, y, float(rng.uniform(-np.pi, np.pi))) for x, y in free_points(grid, rng, args.steps)]
    # Warm-up: compile every kernel and touch every code path once.
    for t in targets[:20]:
        obs = env.step(t)
        if annotator is not None:
            annotator.annotate(obs)

    t0 = time.perf_counter()
    tic = time.perf_counter()
    for t in targets:
        env.raycaster.render(t)
    render_s = time.perf_counter() - tic
    pairs = free_points(grid, rng, 2 * 500)
    tic = time.perf_counter()
    for a, b in zip(pairs[::2], pairs[1::2], strict=True):
        env.navgrid.shortest_path(a, b)
    path_s = time.perf_counter() - tic

    env.reset(spec, Pose(*start))
    tic = time.perf_counter()
    for t in targets:
        env.step(t)
    step_s = time.perf_counter() - tic

    env.reset(spec, Pose(*start))
    both_s = None
    if annotator is not None:
        annotator.reset(seed=args.seed)
        tic = time.perf_counter()
        for t in targets:
            annotator.annotate(env.step(t))
        both_s = time.perf_counter() - tic

    tic = time.perf_counter()
    NavGrid.from_scene(spec)
    grid_s = time.perf_counter() - tic

    k = env.intrinsics
    print(f"camera {k.width}x{k.height}, hfov {k.hfov_deg:.0f} deg; one core; {args.steps} targets; "
          f"max_step_m {env.max_step_m}")
    print(f"render (depth + instance)   {per_second(len(targets), render_s)}")
    print(f"shortest_path (random pair) {per_second(len(pairs) // 2, path_s)}")
    print(f"HouseholdEnv.step           {per_second(len(targets), step_s)}")
    if both_s is None:
        print("step + annotate             (coneqsa.perception.simulated not found: step alone above)")
    else:
        print(f"step + SimulatedAnnotator   {per_second(len(targets), both_s)}   <- observations per second")
    print(f"NavGrid.from_scene          {1e3 * grid_s:.1f} ms (once per scene, cached by HouseholdEnv)")
    print(f"total benchmark time        {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
