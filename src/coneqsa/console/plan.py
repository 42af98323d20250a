"""The floor plan under the console's live layer: the built-in house drawn by the code that draws the episode
figures (``sim.topdown.draw_scene``), as SVG, spanning exactly the view it names in metres.

The page lays the picture over that view and draws the robot, its path and the frontier on top in the same
metres (``view``: x0, y0, x1, y1; y up), so nothing is re-projected by hand. The plan is display only, as
the figures are: it reads the scene, and nothing drawn here reaches the agent.
"""

from __future__ import annotations

import io
import threading
from dataclasses import dataclass, field

import matplotlib
from matplotlib.backends.backend_svg import FigureCanvasSVG
from matplotlib.figure import Figure

from coneqsa.runtime.live import live_scenario
from coneqsa.sim.spec import SceneSpec
from coneqsa.sim.topdown import draw_scene

__all__ = ["Plan", "Plans", "draw_plan"]

_SCALE_IN_PER_M = 0.55
#: matplotlib's rcParams are the process's: two drawings in two threads must not swap them under each other.
_RC_LOCK = threading.Lock()


@dataclass(frozen=True, slots=True)
class Plan:
    """An SVG picture of a house and the view it spans (metres: x0, y0, x1, y1)."""

    svg: bytes
    view: tuple[float, float, float, float]


def draw_plan(spec: SceneSpec) -> Plan:
    """``spec`` drawn edge to edge over the view ``draw_scene`` frames (the house, a margin, the scale bar)."""
    x0, y0, x1, y1 = spec.bounds
    view = (x0 - 0.3, y0 - 1.0, x1 + 0.3, y1 + 0.3)
    w, h = view[2] - view[0], view[3] - view[1]
    with _RC_LOCK, matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "coneqsa"}):
        fig = Figure(figsize=(w * _SCALE_IN_PER_M, h * _SCALE_IN_PER_M))
        FigureCanvasSVG(fig)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        draw_scene(spec, ax, show_labels=True, legend=False)
        ax.set_xlim(view[0], view[2])
        ax.set_ylim(view[1], view[3])
        ax.set_aspect("auto")
        buf = io.BytesIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return Plan(buf.getvalue(), view)


@dataclass
class Plans:
    """The plans of built-in houses a console has shown (the house ``coneqsa live --scene`` and ``console
    --house`` explore), each drawn once however many pages ask at the same time."""

    keep: int = 8
    _drawn: dict[int, Plan] = field(default_factory=dict)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def of(self, seed: int) -> Plan:
        with self._lock:
            if seed not in self._drawn:
                if len(self._drawn) >= self.keep:
                    self._drawn.pop(next(iter(self._drawn)))
                self._drawn[seed] = draw_plan(live_scenario(seed).scene)  # type: ignore[arg-type]
            return self._drawn[seed]
