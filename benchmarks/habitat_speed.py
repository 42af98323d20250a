"""Frames per second of the Habitat environment on a built-in house exported for habitat-sim.

Needs habitat_sim: run it in the root ``scripts/habitat/real_sim.sh`` makes,
``scripts/habitat/real_sim.sh run python benchmarks/habitat_speed.py``. For the paper's camera (640x480,
hfov 120, tilt -30) and the built-in one (160x120, level) it prints: the export and navmesh build, the
simulator's start, RGB + depth renders per second (``get_sensor_observations`` alone), and whole
``HabitatEnv.step`` calls per second (navmesh path, move, render, depth clean-up and the instance labels
from depth). ``benchmarks/habitat_episodes.py`` gives seconds per episode.
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.io import resolve_scene
from coneqsa.envs.habitat import HabitatEnv, HabitatSettings
from coneqsa.envs.habitat.export import export_scene
from coneqsa.types import CameraIntrinsics, Pose

CAMERAS = {
    "paper 640x480 hfov 120 tilt -30": {},
    "built-in 160x120 hfov 120 level": {"width": CameraIntrinsics().width, "height": CameraIntrinsics().height,
                                        "hfov_deg": CameraIntrinsics().hfov_deg, "tilt_deg": 0.0},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200, help="renders and steps timed per camera")
    ap.add_argument("--scene", type=int, default=0, help="which house of the generated test split")
    ap.add_argument("--frames-out", type=Path, help="also write each camera's first RGB frame here (PNG)")
    args = ap.parse_args()
    scenario = generate_dataset("test", n_scenes=args.scene + 1, seed=0).scenarios[args.scene]
    spec = resolve_scene(scenario)
    start = Pose(scenario.init_pose.x, scenario.init_pose.y, scenario.init_pose.yaw)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        export_scene(spec, Path(tmp))
        print(f"house {spec.id}: {len(spec.rooms)} rooms, {len(spec.objects)} objects; "
              f"glb export {time.perf_counter() - t0:.2f} s")
        for name, camera in CAMERAS.items():
            _camera(name, HabitatSettings(export_dir=Path(tmp), **camera), spec, start, args.frames, args.frames_out)


def _camera(name: str, settings: HabitatSettings, spec, start: Pose, frames: int, frames_out: Path | None) -> None:
    env = HabitatEnv(settings)
    try:
        t0 = time.perf_counter()
        obs = env.reset(spec, start, seed=0)
        first = time.perf_counter() - t0  # the navmesh (first camera only) and the simulator's start
        if frames_out is not None and obs.rgb is not None:
            from PIL import Image

            frames_out.mkdir(parents=True, exist_ok=True)
            png = frames_out / f"{spec.id}-{settings.width}x{settings.height}.png"
            Image.fromarray(obs.rgb).save(png)
            print(f"wrote {png}")
        sim = env._sim  # the simulator itself, to time its renders alone
        t0 = time.perf_counter()
        for _ in range(frames):
            sim.get_sensor_observations()
        render = frames / (time.perf_counter() - t0)
        far = Pose(start.x + 3.0 * math.cos(start.yaw), start.y + 3.0 * math.sin(start.yaw), start.yaw)
        t0 = time.perf_counter()
        for i in range(frames):
            env.step(far if i % 2 == 0 else start)
        steps = frames / (time.perf_counter() - t0)
        print(f"{name}: first reset {first:.2f} s; RGB+depth renders {render:.0f}/s; "
              f"HabitatEnv.step {steps:.0f}/s (path, move, render, labels)")
    finally:
        env.close()


if __name__ == "__main__":
    main()
