"""The static episode figure: floor plan with the trajectory (left), question timeline (right)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from coneqsa.bench.figures.plan import draw_plan, plan_legend
from coneqsa.bench.figures.scene import (
    CELL_M,
    SceneContext,
    display_grid,
    episode_masks,
    episode_poses,
    find_scene,
)
from coneqsa.bench.figures.timeline_chart import draw_timeline, timeline_legend
from coneqsa.bench.glyphs import drawable
from coneqsa.errors import writing
from coneqsa.timeline import EpisodeLog, read_episode

__all__ = ["episode_figure", "save_episode_figure", "scheduling_table"]


def scheduling_table() -> dict[str, str]:
    """Each named method's scheduling rule ("priority" or "fifo"), for ``read_episode(scheduling=...)``:
    the timeline explains a wait by FIFO order or by the priorities accordingly."""
    from coneqsa.methods import METHODS

    return {name: "fifo" if m.pool.use == "fifo" else "priority" for name, m in METHODS.items()}


def _title(ep: EpisodeLog, ctx: SceneContext) -> str:
    s = ep.summary
    team = f", {ep.robots} robots" if ep.team else ""
    head = (f"{ep.scenario} · {ep.method} — Acc {s.acc:.2f} · NS {s.ns:.2f} · NUWL-exact {s.nuwl_exact:.2f}"
            f" ({s.n_questions} questions, {len(ep.steps)} steps{team})")
    if not ep.complete:
        head += " — incomplete log"
    if ctx.spec is None:
        head += f"\nno scene available ({ctx.note}): trajectory on a blank plan"
    return head


def _plan_size(ctx: SceneContext, masks: np.ndarray) -> tuple[float, float]:
    """Width and height in metres of what the plan panel shows."""
    if ctx.spec is not None:
        x0, y0, x1, y1 = ctx.spec.bounds
        return x1 - x0 + 0.6, y1 - y0 + 1.3
    return masks.shape[2] * CELL_M + 0.6, masks.shape[1] * CELL_M + 1.3


def episode_figure(ep: EpisodeLog, ctx: SceneContext) -> Figure:
    """The static figure: floor plan with trajectory (left) and question timeline (right)."""
    poses = episode_poses(ep, ctx)
    x0, y0, nx, ny = display_grid(ep, ctx, poses)
    masks = episode_masks(ctx.spec, ep, poses, (x0, y0), (nx, ny))
    w, h = _plan_size(ctx, masks)
    plan_w = min(9.0, max(5.0, w * 0.62))
    height = max(5.8, min(9.0, plan_w * h / w + 1.6), 1.25 * len(ep.questions) + 1.8)
    fig = Figure(figsize=(plan_w + 8.0, height))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(1, 2, width_ratios=[plan_w, 8.0], wspace=0.12, left=0.02, right=0.97, top=0.9,
                            bottom=0.13)
    plan = fig.add_subplot(grid[0, 0])
    draw_plan(plan, ep, ctx, poses, masks, (x0, y0))
    plan_legend(plan, ep, ctx.spec is not None)
    tl = fig.add_subplot(grid[0, 1])
    draw_timeline(tl, ep)
    timeline_legend(tl, fig, ep)
    fig.suptitle(_title(ep, ctx), fontsize=10.5, fontweight="bold")
    return fig


def save_episode_figure(log: str | Path, out: str | Path, *, dataset: str | Path | None = None,
                        dpi: int = 110) -> Path:
    """Read ``log``, find its scene, and write the static episode figure to ``out`` (PNG or any Agg format)."""
    ep = read_episode(log, scheduling=scheduling_table())
    ctx = find_scene(log, ep.scenario, dataset)
    out = Path(out)
    figure = drawable(episode_figure(ep, ctx))
    with writing(out):
        out.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(out, dpi=dpi)
    return out
