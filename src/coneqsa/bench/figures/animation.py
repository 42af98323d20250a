"""The step-by-step GIF of an episode: the plan so far, the current view, the pool's priorities and
the timeline up to now."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.text import Text

from coneqsa.bench.figures.episode import scheduling_table
from coneqsa.bench.figures.plan import PlanArtists, draw_plan, fog_rgba, frontiers_after, step_targets, trail
from coneqsa.bench.figures.scene import SceneContext, display_grid, episode_masks, episode_poses, find_scene
from coneqsa.bench.figures.style import question_color
from coneqsa.bench.figures.timeline_chart import draw_timeline
from coneqsa.bench.glyphs import drawable
from coneqsa.errors import writing
from coneqsa.protocol import Enqueued, Selected
from coneqsa.timeline import EpisodeLog, pool_at, read_episode
from coneqsa.types import CameraIntrinsics, Pose

if TYPE_CHECKING:
    from coneqsa.sim.camera import Raycaster

__all__ = ["frame_steps", "save_episode_animation"]


def frame_steps(n_steps: int, max_frames: int) -> list[int]:
    """Which step counts (0 = start .. n_steps) become frames: all, or evenly spaced with both ends kept."""
    if n_steps + 1 <= max_frames:
        return list(range(n_steps + 1))
    return sorted({round(v) for v in np.linspace(0, n_steps, max(2, max_frames))})


def save_episode_animation(log: str | Path, out: str | Path, *, dataset: str | Path | None = None,
                           max_frames: int = 60, dpi: int = 72, fps: int = 4,
                           on_frame: Callable[[int, int], None] | None = None) -> Path:
    """Write the episode step by step as a GIF: plan so far, the current view, the pool's priorities and
    the timeline up to now. ``on_frame(done, total)`` is called after each frame (progress)."""
    from matplotlib.animation import PillowWriter

    ep = read_episode(log, scheduling=scheduling_table())
    ctx = find_scene(log, ep.scenario, dataset)
    poses = episode_poses(ep, ctx)
    x0, y0, nx, ny = display_grid(ep, ctx, poses)
    masks = episode_masks(ctx.spec, ep, poses, (x0, y0), (nx, ny))
    frames = frame_steps(len(ep.steps), max_frames)
    fig, panels = _animation_figure(ep, ctx, poses, masks, (x0, y0))
    out = Path(out)
    writer = PillowWriter(fps=fps)
    with writing(out), writer.saving(fig, str(out), dpi):
        for i, k in enumerate(frames):
            panels.update(k)
            drawable(fig)
            writer.grab_frame()
            if k == frames[-1]:
                for _ in range(2 * fps):  # hold the last frame a moment before the GIF loops
                    writer.grab_frame()
            if on_frame:
                on_frame(i + 1, len(frames))
    return out


@dataclass
class _AnimPanels:
    """The artists of the animation figure and how one frame (``k`` steps done) updates them."""

    ep: EpisodeLog
    poses: list[Pose]
    masks: np.ndarray
    plan: PlanArtists
    view_ax: Axes
    view_img: AxesImage
    caster: Raycaster | None
    pool_ax: Axes
    pool_max: float
    timeline_veil: Rectangle | None
    now_line: Line2D
    title: Text
    blank: bool

    def update(self, k: int) -> None:
        ep, pose = self.ep, self.poses[k]
        t = ep.steps[k - 1].t if k > 0 else 0.0
        if k == len(ep.steps):
            t = ep.end_t
        segs, colors = trail(ep, self.poses, k)
        self.plan.trail.set_segments(list(segs))
        self.plan.trail.set_colors(colors)
        self.plan.fog.set_data(fog_rgba(self.masks[k], self.blank))
        where, colors = step_targets(ep, k)
        self.plan.targets.set_offsets(where)
        if colors:
            self.plan.targets.set_color(colors)
        self.plan.frontiers.set_offsets(frontiers_after(ep, k))
        self.plan.here.set_data([pose.x], [pose.y])
        self.plan.heading.set_data([pose.x, pose.x + 0.7 * math.cos(pose.yaw)],
                                   [pose.y, pose.y + 0.7 * math.sin(pose.yaw)])
        serving = ep.steps[k - 1].qid if k > 0 else None
        if self.caster is not None:
            depth, inst = self.caster.render(pose)
            self.view_img.set_data(self.caster.false_color(depth, inst))
        who = f" by robot {ep.steps[k - 1].robot}" if k > 0 and ep.team else ""
        self.view_ax.set_title(f"view after step {k}{who}" + (f" (for {ep.label(serving)})" if serving else ""),
                               fontsize=8)
        self._draw_pool(t, serving)
        if self.timeline_veil is not None:
            self.timeline_veil.set_x(t)
        self.now_line.set_xdata([t, t])
        self.title.set_text(f"{ep.scenario} · {ep.method} — t = {t:g} s, step {k}/{len(ep.steps)}")

    def _draw_pool(self, t: float, serving: str | None) -> None:
        ax, ep = self.pool_ax, self.ep
        ax.clear()
        pool = sorted(pool_at(ep, t).items(), key=lambda kv: -kv[1])
        labels = [ep.label(q) for q, _ in pool]
        ax.barh(range(len(pool)), [p for _, p in pool], color=[question_color(ep, q) for q, _ in pool],
                edgecolor=["black" if q == serving else "none" for q, _ in pool], linewidth=1.5)
        ax.set_yticks(range(len(pool)))
        ax.set_yticklabels(labels, fontsize=7)
        ax.invert_yaxis()
        ax.set_xlim(0, self.pool_max * 1.1)
        ax.set_ylim(len(ep.questions) - 0.5, -0.5)
        ax.tick_params(axis="x", labelsize=6)
        ax.set_title("pool priorities (latest selection)", fontsize=8)
        if not pool:
            ax.text(0.5, 0.5, "pool empty", transform=ax.transAxes, ha="center", va="center", fontsize=8,
                    color="#777777")


def _animation_figure(ep: EpisodeLog, ctx: SceneContext, poses: list[Pose], masks: np.ndarray,
                      origin: tuple[float, float]) -> tuple[Figure, _AnimPanels]:
    fig = Figure(figsize=(12.0, 8.6))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.75, 1.0], height_ratios=[1.45, 1.0], left=0.07, right=0.97,
                            top=0.94, bottom=0.06, wspace=0.08, hspace=0.12)
    plan_ax = fig.add_subplot(grid[0, 0])
    plan = draw_plan(plan_ax, ep, ctx, poses, masks, origin, upto=0, labels=True)
    side = grid[0, 1].subgridspec(2, 1, height_ratios=[1.0, 1.0], hspace=0.35)
    view_ax = fig.add_subplot(side[0, 0])
    view_ax.set_axis_off()
    caster = None
    k = CameraIntrinsics()
    if ctx.spec is not None:
        from coneqsa.sim.camera import Raycaster

        caster = Raycaster(ctx.spec, k)
        view_img = view_ax.imshow(np.zeros((k.height, k.width, 3), dtype=np.uint8), interpolation="nearest")
    else:
        view_img = view_ax.imshow(np.full((k.height, k.width, 3), 240, dtype=np.uint8))
        view_ax.text(0.5, 0.5, f"no view:\n{ctx.note}", transform=view_ax.transAxes, ha="center", va="center",
                     fontsize=7, color="#777777")
    pool_ax = fig.add_subplot(side[1, 0])
    tl = fig.add_subplot(grid[1, :])
    veil = draw_timeline(tl, ep, now=0.0)
    now_line = tl.axvline(0.0, color="black", linewidth=1.0, zorder=21)
    priorities = [p for e in ep.events if isinstance(e, Selected) for p in e.priorities.values()]
    priorities += [e.priority for e in ep.events if isinstance(e, Enqueued)]
    title = fig.suptitle("", fontsize=10, fontweight="bold")
    panels = _AnimPanels(ep, poses, masks, plan, view_ax, view_img, caster, pool_ax,
                         max(priorities, default=1.0), veil, now_line, title, ctx.spec is None)
    return fig, panels
