"""The floor-plan panel: the plan, fog over floor never seen, the trajectory coloured by question (a
team's: each robot's in its own colour, its steps dotted in the colour of the question they served),
step targets, frontiers, remembered objects, and where each question was answered."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection, PathCollection
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from coneqsa.bench.figures.scene import BLANK_VIEW_M, CELL_M, SceneContext
from coneqsa.bench.figures.style import question_color, robot_color
from coneqsa.protocol import ScenarioFinished
from coneqsa.timeline import EpisodeLog, QuestionTimeline
from coneqsa.types import Pose

__all__ = ["PlanArtists", "draw_plan", "fog_rgba", "frontiers_after", "plan_legend", "step_targets", "trail"]


@dataclass
class PlanArtists:
    """What an animation frame updates on the plan."""

    trail: LineCollection
    targets: PathCollection
    frontiers: PathCollection
    fog: AxesImage
    here: Line2D
    heading: Line2D


def draw_plan(ax: Axes, ep: EpisodeLog, ctx: SceneContext, poses: list[Pose], masks: np.ndarray,
               origin: tuple[float, float], upto: int | None = None, labels: bool = True) -> PlanArtists:
    """Floor plan, fog over unseen floor, the trajectory coloured by question, targets, answers."""
    from coneqsa.sim.topdown import draw_scene

    n = len(poses) - 1 if upto is None else upto
    if ctx.spec is not None:
        draw_scene(ctx.spec, ax, show_labels=labels, legend=False)
        x0, y0, x1, y1 = ctx.spec.bounds
    else:
        ny, nx = masks.shape[1:]
        x0, y0 = origin
        x1, y1 = x0 + nx * CELL_M, y0 + ny * CELL_M
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="#fafafa", edgecolor="#bbbbbb",
                               linewidth=0.8, linestyle="--", zorder=0))
        ax.set_xlim(x0 - 0.3, x1 + 0.3)
        ax.set_ylim(y0 - 1.0, y1 + 0.3)
        ax.set_aspect("equal")
        ax.set_axis_off()
    extent = (x0, x0 + masks.shape[2] * CELL_M, y0, y0 + masks.shape[1] * CELL_M)
    fog = ax.imshow(fog_rgba(masks[n], ctx.spec is None), extent=extent, origin="lower", interpolation="nearest",
                    zorder=9.5)
    xy = np.array([[p.x, p.y] for p in poses])
    segs, colors = trail(ep, poses, n)
    path = LineCollection(list(segs), colors=colors, linewidths=2.2, zorder=12, capstyle="round")
    ax.add_collection(path)
    if upto is None and len(xy) > 1:
        ax.scatter(xy[1:, 0], xy[1:, 1], s=6, c=[question_color(ep, s.qid) for s in ep.steps], zorder=12.5,
                   linewidths=0)
    where, colors = step_targets(ep, n)
    targets = ax.scatter(where[:, 0], where[:, 1], marker="x", s=14, linewidths=0.8, c=colors or None, alpha=0.75,
                         zorder=11)
    fr = frontiers_after(ep, n)
    frontiers = ax.scatter(fr[:, 0], fr[:, 1], marker="^", s=22, c="#2ca02c", edgecolors="black", linewidths=0.4,
                           zorder=11.5)
    if upto is None:
        objs = _remembered(ep)
        if objs.size:
            ax.scatter(objs[:, 0], objs[:, 1], marker="D", s=10, c="#7b2cbf", edgecolors="white", linewidths=0.4,
                       zorder=11.4, alpha=0.9)
    starts = [(p[0], p[1]) for p in ep.team] if ep.team else [(xy[0, 0], xy[0, 1])]
    for r, (sx, sy) in enumerate(starts):
        ax.plot([sx], [sy], marker="s", color=robot_color(r) if ep.team else "black", markersize=6, zorder=14)
        ax.annotate(f"start r{r}" if ep.team else "start", (sx, sy), xytext=(-6, -9), textcoords="offset points",
                    fontsize=6.5, ha="right", zorder=14,
                    bbox={"boxstyle": "round,pad=0.1", "fc": "white", "alpha": 0.8, "lw": 0})
    here = Line2D([xy[n, 0]], [xy[n, 1]], marker="o", color="black", markerfacecolor="white", markersize=7,
                  markeredgewidth=1.6, zorder=15)
    ax.add_line(here)
    yaw = poses[n].yaw
    heading = Line2D([xy[n, 0], xy[n, 0] + 0.7 * math.cos(yaw)], [xy[n, 1], xy[n, 1] + 0.7 * math.sin(yaw)],
                     color="black", linewidth=1.6, zorder=15)
    ax.add_line(heading)
    if upto is None:
        _mark_answers(ax, ep, xy)
    return PlanArtists(path, targets, frontiers, fog, here, heading)


def trail(ep: EpisodeLog, poses: list[Pose], n: int) -> tuple[np.ndarray, list[str]]:
    """The segments of the first ``n`` steps (an (n, 2, 2) array) and their colours: from the pose before
    each step to the one after, coloured by the question it served; a team's from the same robot's
    previous pose, coloured by robot."""
    if not ep.team:
        xy = np.array([[p.x, p.y] for p in poses[:n + 1]], dtype=float).reshape(-1, 2)
        segs = np.stack([xy[:-1], xy[1:]], axis=1) if len(xy) > 1 else np.zeros((0, 2, 2))
        return segs, [question_color(ep, s.qid) for s in ep.steps[:n]]
    last = {r: (p[0], p[1]) for r, p in enumerate(ep.team)}
    segs, colors = [], []
    for s in ep.steps[:n]:
        here = (s.pose[0], s.pose[1])
        segs.append([last.get(s.robot, here), here])
        last[s.robot] = here
        colors.append(robot_color(s.robot))
    return np.array(segs, dtype=float).reshape(-1, 2, 2), colors


def step_targets(ep: EpisodeLog, n: int) -> tuple[np.ndarray, list[str]]:
    """The targets of the first ``n`` steps (an (m, 2) array) and the colour of the question each served."""
    shown = [s for s in ep.steps[:n] if s.target is not None]
    return np.array([s.target for s in shown], dtype=float).reshape(-1, 2), [question_color(ep, s.qid) for s in shown]


def frontiers_after(ep: EpisodeLog, n: int) -> np.ndarray:
    """The agent's frontier centroids after step ``n`` (an (m, 2) array; empty before any step)."""
    pts = ep.steps[n - 1].frontiers if n > 0 else ()
    return np.array(pts, dtype=float).reshape(-1, 2)


def _remembered(ep: EpisodeLog) -> np.ndarray:
    """Where the agent's memory placed the objects it remembered at the end, as an (m, 2) array."""
    for e in reversed(ep.events):
        if isinstance(e, ScenarioFinished):
            return np.array([(x, y) for _, x, y, _ in e.objects], dtype=float).reshape(-1, 2)
    return np.zeros((0, 2))


def fog_rgba(mask: np.ndarray, blank: bool = False) -> np.ndarray:
    """RGBA veil: white over floor never seen, clear where seen; on a blank plan, a blue tint where seen."""
    rgba = np.zeros((*mask.shape, 4), dtype=np.float32)
    if blank:
        rgba[..., :3] = (0.55, 0.7, 0.95)
        rgba[..., 3] = np.where(mask, 0.35, 0.0)
    else:
        rgba[..., :3] = 1.0
        rgba[..., 3] = np.where(mask, 0.0, 0.6)
    return rgba


def _mark_answers(ax: Axes, ep: EpisodeLog, xy: np.ndarray) -> None:
    """A marker at the pose where each question was answered (one white marker where several were), with
    the labels of one pose stacked beside it."""
    at: dict[int, list[QuestionTimeline]] = {}
    for q in ep.questions:
        if q.t_answer is not None:
            at.setdefault(sum(1 for s in ep.steps if s.t <= q.t_answer + 1e-9), []).append(q)
    for k, group in at.items():
        x, y = xy[k]
        first = group[0]
        if len(group) == 1:
            ax.plot([x], [y], marker="*" if first.direct else "o", markersize=13 if first.direct else 8,
                    color=question_color(ep, first.qid), markeredgecolor="black", markeredgewidth=0.8, zorder=16)
        else:
            ax.plot([x], [y], marker="o", markersize=9, color="white", markeredgecolor="black",
                    markeredgewidth=1.2, zorder=16)
        for j, q in enumerate(group):
            color = question_color(ep, q.qid)
            mark = "✓" if q.correct else "✗"
            text = f"{q.label} {mark}{' direct' if q.direct else ''} t={q.t_answer:g}s"
            ax.annotate(text, (x, y), xytext=(9, 7 + 11 * j), textcoords="offset points", fontsize=7,
                        color=color, fontweight="bold", zorder=17,
                        bbox={"boxstyle": "round,pad=0.15", "fc": "white", "alpha": 0.85, "ec": color, "lw": 0.6})


def plan_legend(ax: Axes, ep: EpisodeLog, has_scene: bool) -> None:
    if ep.team:
        handles = [Line2D([], [], color=robot_color(r), linewidth=2.2, label=f"robot {r}") for r in range(ep.robots)]
        handles += [Line2D([], [], marker="o", linestyle="none", markersize=4, color=question_color(ep, q.qid),
                           label=f"step for {q.label}") for q in ep.questions if q.steps]
    else:
        handles = [Line2D([], [], color=question_color(ep, q.qid), linewidth=2.2, label=f"steps for {q.label}")
                   for q in ep.questions if q.steps]
    handles += [
        Line2D([], [], marker="x", linestyle="none", color="#444444", label="step target"),
        Line2D([], [], marker="^", linestyle="none", color="#2ca02c", markeredgecolor="black",
               label="frontier (agent's map, last step)"),
        Line2D([], [], marker="D", linestyle="none", color="#7b2cbf", markersize=4,
               label="remembered object (agent's memory)"),
        Line2D([], [], marker="o", linestyle="none", color="#999999", markeredgecolor="black",
               label="answered here (white: several)"),
        Line2D([], [], marker="*", linestyle="none", color="#999999", markeredgecolor="black", markersize=10,
               label="answered directly"),
    ]
    if has_scene:
        handles.append(Patch(facecolor="white", edgecolor="#bbbbbb", label="faded: never in view"))
    else:
        handles.append(Patch(facecolor=(0.55, 0.7, 0.95, 0.35), edgecolor="none",
                             label=f"within {BLANK_VIEW_M:g} m of a view"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=4, fontsize=6.5,
              frameon=False, handlelength=1.6, columnspacing=1.0)
