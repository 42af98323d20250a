"""Top-down floor plans of a scene spec: rooms, walls, doors, objects and a scale bar.

``draw_scene`` draws on an Axes it is given (or on a new Figure it makes), so an episode figure can
use the plan as its bottom layer and draw paths and poses on top (plan layers use zorder < 10).
Only the object-oriented matplotlib API is used, never pyplot, so it works headless (Agg) and
leaves no global figure state behind.
"""

from __future__ import annotations

import math
from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Arc, Circle, Patch, Rectangle

from coneqsa.catalog import CATEGORIES
from coneqsa.errors import writing
from coneqsa.sim.geometry import wall_boxes
from coneqsa.sim.spec import DoorSpec, ObjectSpec, SceneSpec

__all__ = ["FAMILIES", "ROOM_COLORS", "draw_scene", "family_of", "save_scene_image"]

#: Floor fill of each room type.
ROOM_COLORS: dict[str, str] = {
    "kitchen": "#fbe3c0", "living room": "#dcefd2", "dining room": "#f6d9d5", "bedroom": "#d8e3f7",
    "bathroom": "#cdeef0", "hallway": "#ececec", "office": "#e7dcf4", "laundry room": "#f1edcf",
}
_ROOM_DEFAULT = "#f4f4f4"

#: Object families (drawing colour, member categories); a category in none of them is drawn grey.
FAMILIES: dict[str, tuple[str, tuple[str, ...]]] = {
    "appliance": ("#e07b39", ("refrigerator", "stove", "oven", "dishwasher", "microwave", "kettle", "toaster",
                              "washing machine", "dryer", "iron", "vacuum cleaner", "space heater", "fan")),
    "table / counter": ("#a0703c", ("kitchen counter", "dining table", "coffee table", "desk", "nightstand",
                                    "tv stand", "ironing board")),
    "seating": ("#c94f6d", ("sofa", "armchair", "chair", "office chair")),
    "bed": ("#6d7fcc", ("bed", "crib")),
    "storage": ("#7a6a58", ("cabinet", "wardrobe", "dresser", "bookshelf", "shoe rack", "coat rack")),
    "plumbing": ("#4fa3b8", ("sink", "toilet", "bathtub", "shower")),
    "electronics / lamp": ("#3b3b3b", ("tv", "monitor", "laptop", "printer", "floor lamp", "table lamp")),
    "decor": ("#5a9e4b", ("plant", "vase", "candle", "rug", "guitar", "teddy bear")),
    "small item": ("#b48ad6", ("cup", "book", "remote control", "backpack", "suitcase", "umbrella", "toolbox",
                               "trash can", "laundry basket")),
    "safety": ("#e02020", ("fire extinguisher", "smoke detector", "first aid kit")),
    "wall fixture": ("#59b7e8", ("window", "mirror", "towel")),
}
_FAMILY_OF = {cat: fam for fam, (_, cats) in FAMILIES.items() for cat in cats}
_OTHER_COLOR = "#999999"
_WALL_COLOR = "#2b2b2b"
_DOOR_COLOR = "#8a5a2b"


def family_of(category: str) -> str:
    """The drawing family of a category ("other" for one no family lists)."""
    return _FAMILY_OF.get(category, "other")


def _color(category: str) -> str:
    fam = _FAMILY_OF.get(category)
    return FAMILIES[fam][0] if fam else _OTHER_COLOR


def draw_scene(spec: SceneSpec, ax: Axes | None = None, *, show_labels: bool = True,
               legend: bool = True) -> Axes:
    """Draw the floor plan of ``spec`` on ``ax`` (a new Figure's Axes when None) and return the Axes.

    Metres on both axes, equal aspect, axes hidden; the view covers the house plus a margin for the
    scale bar. Rooms are filled by type and named, walls are the spec's derived wall boxes (door
    openings left open), doors get a leaf and swing arc, objects their footprints coloured by family,
    surface objects over their supports, ceiling objects as dashed circles.
    """
    if ax is None:
        fig = Figure(figsize=_figsize(spec))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot(1, 1, 1)
    x0, y0, x1, y1 = spec.bounds
    for room in spec.rooms:
        rx0, ry0, rx1, ry1 = room.rect
        fill = ROOM_COLORS.get(room.type, _ROOM_DEFAULT)
        ax.add_patch(Rectangle((rx0, ry0), rx1 - rx0, ry1 - ry0, facecolor=fill, edgecolor="none", zorder=0))
    supports = {o.on for o in spec.objects if o.on}
    for obj in sorted(_drawn(spec), key=_layer):
        _draw_object(ax, obj, show_labels, carries=obj.id in supports)
    for w in wall_boxes(spec):
        ax.add_patch(Rectangle((w.x0, w.y0), w.x1 - w.x0, w.y1 - w.y0, facecolor=_WALL_COLOR,
                               edgecolor="none", zorder=5))
    for door in spec.doors:
        _draw_door(ax, spec, door)
    if show_labels:
        for room in spec.rooms:
            x, y = _label_spot(spec, room.id)
            ax.text(x, y, room.name, ha="center", va="center", fontsize=7, fontweight="bold", color="#333333",
                    zorder=9, bbox={"boxstyle": "round,pad=0.15", "facecolor": "white", "alpha": 0.7,
                                    "linewidth": 0})
    _scale_bar(ax, x0, y0 - 0.45, 2.0 if x1 - x0 < 25 else 5.0)
    if legend:
        used = sorted({family_of(o.category) for o in _drawn(spec)}, key=lambda f: list(FAMILIES).index(f)
                      if f in FAMILIES else len(FAMILIES))
        handles = [Patch(facecolor=FAMILIES[f][0] if f in FAMILIES else _OTHER_COLOR, label=f) for f in used]
        if handles:
            ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0),
                      ncol=min(6, len(handles)), fontsize=6, frameon=False, handlelength=1.2,
                      columnspacing=1.0)
    ax.set_xlim(x0 - 0.3, x1 + 0.3)
    ax.set_ylim(y0 - 1.0, y1 + 0.3)
    ax.set_aspect("equal")
    ax.set_axis_off()
    return ax


def save_scene_image(spec: SceneSpec, path: str | Path, dpi: int = 150, *, show_labels: bool = True) -> Path:
    """Write the floor plan of ``spec`` to ``path`` (format from its suffix, e.g. .png); return the path."""
    path = Path(path)
    fig = Figure(figsize=_figsize(spec))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    draw_scene(spec, ax, show_labels=show_labels)
    area = sum(r.area for r in spec.rooms)
    ax.set_title(f"{spec.id}: {len(spec.rooms)} rooms, {area:.0f} m², {len(spec.objects)} objects",
                 fontsize=9)
    with writing(path):
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
    return path


def _figsize(spec: SceneSpec) -> tuple[float, float]:
    x0, y0, x1, y1 = spec.bounds
    scale = 0.75  # inches per metre
    return (max(4.0, (x1 - x0 + 0.6) * scale), max(3.0, (y1 - y0 + 1.3) * scale + 0.6))


def _drawn(spec: SceneSpec) -> list[ObjectSpec]:
    """The objects a plan shows: not the floor and wall slabs (the room's fill and its walls are them)."""
    return [o for o in spec.objects if o.category not in CATEGORIES or CATEGORIES[o.category].kind != "surface"]


def _layer(obj: ObjectSpec) -> int:
    """Draw order: rugs, floor objects, things on them, wall fixtures, ceiling fixtures."""
    if obj.on is not None:
        return 2
    if obj.elevation == 0.0:
        return 0 if obj.height <= 0.05 else 1
    return 4 if obj.category == "smoke detector" or obj.elevation >= 2.0 else 3


def _draw_object(ax: Axes, obj: ObjectSpec, show_labels: bool, carries: bool) -> None:
    """Footprint and label; the label of a support (``carries``) goes to its edge, off what stands on it."""
    fx0, fy0, fx1, fy1 = obj.footprint
    color = _color(obj.category)
    layer = _layer(obj)
    if layer == 4:
        r = max(obj.size) / 2 + 0.05
        ax.add_patch(Circle(obj.position, r, facecolor="none", edgecolor=color, linestyle="--",
                            linewidth=0.8, zorder=7))
    else:
        alpha = 0.35 if layer == 0 else 0.9
        ax.add_patch(Rectangle((fx0, fy0), fx1 - fx0, fy1 - fy0, facecolor=color, alpha=alpha,
                               edgecolor="black" if layer == 2 else "#222222",
                               linewidth=0.5 if layer == 2 else 0.3, zorder=1 + layer))
    if not show_labels:
        return
    w, h = fx1 - fx0, fy1 - fy0
    label = obj.category.replace(" ", "\n") if max(w, h) < 1.0 and " " in obj.category else obj.category
    rotation = 90 if h > 1.6 * w and h > 0.6 else 0
    if layer == 3:  # wall fixture: label just inside the room, off the wall
        x, y = obj.position
        ax.text(x, y, obj.category, fontsize=3.5, ha="center", va="center", color="#0b4f75",
                rotation=rotation, zorder=8)
        return
    x, y = obj.position
    if carries:  # the long edge nearest the bottom or left
        label = obj.category
        x, y, va, ha = (fx0 + 0.04, y, "center", "left") if rotation else (x, fy0 + 0.04, "bottom", "center")
    else:
        va, ha = "center", "center"
    ax.text(x, y, label, fontsize=4 if layer != 2 else 3.5, ha=ha, va=va,
            color="white" if layer == 1 and color in _DARK else "black", rotation=rotation,
            zorder=8 if layer == 2 else 7, linespacing=0.9)


_DARK = {FAMILIES[f][0] for f in ("electronics / lamp", "storage", "bed", "seating", "table / counter")}


def _draw_door(ax: Axes, spec: SceneSpec, door: DoorSpec) -> None:
    """Door leaf and swing arc into the first room of the door, hinged at one jamb."""
    cx, cy = door.center
    room = spec.room(door.rooms[0])
    rx0, ry0, rx1, _ = room.rect
    half = door.width / 2
    if min(abs(cx - rx0), abs(cx - rx1)) < 1e-6:  # door in a vertical wall
        into = 1.0 if abs(cx - rx0) < 1e-6 else -1.0
        hinge = (cx, cy - half)
        leaf_end = (cx + into * door.width, cy - half)
        theta = (0.0, 90.0) if into > 0 else (90.0, 180.0)
    else:
        into = 1.0 if abs(cy - ry0) < 1e-6 else -1.0
        hinge = (cx - half, cy)
        leaf_end = (cx - half, cy + into * door.width)
        theta = (0.0, 90.0) if into > 0 else (270.0, 360.0)
    ax.plot([hinge[0], leaf_end[0]], [hinge[1], leaf_end[1]], color=_DOOR_COLOR, linewidth=1.2, zorder=6,
            solid_capstyle="butt")
    ax.add_patch(Arc(hinge, 2 * door.width, 2 * door.width, theta1=theta[0], theta2=theta[1],
                     color=_DOOR_COLOR, linewidth=0.6, linestyle=":", zorder=6))


def _label_spot(spec: SceneSpec, room_id: str) -> tuple[float, float]:
    """Where a room's name covers the fewest objects and door swings, near the room's middle."""
    room = spec.room(room_id)
    rx0, ry0, rx1, ry1 = room.rect
    half_w, half_h = 0.04 * len(room.name) + 0.1, 0.16
    cx, cy = (rx0 + rx1) / 2, (ry0 + ry1) / 2
    blockers = [o.footprint for o in _drawn(spec) if o.room == room_id]
    for d in spec.doors:
        if room_id in d.rooms:
            x, y = d.center
            blockers.append((x - d.width, y - d.width, x + d.width, y + d.width))
    best, best_score = (cx, cy), math.inf
    xs = _steps(rx0 + half_w + 0.05, rx1 - half_w - 0.05, cx)
    ys = _steps(ry0 + half_h + 0.05, ry1 - half_h - 0.05, cy)
    for x in xs:
        for y in ys:
            covered = sum(max(0.0, min(x + half_w, b[2]) - max(x - half_w, b[0]))
                          * max(0.0, min(y + half_h, b[3]) - max(y - half_h, b[1])) for b in blockers)
            score = covered * 100 + math.hypot(x - cx, (y - cy) * 1.5)
            if score < best_score:
                best, best_score = (x, y), score
    return best


def _steps(lo: float, hi: float, mid: float, step: float = 0.1) -> list[float]:
    if hi <= lo:
        return [mid]
    return [lo + i * step for i in range(int((hi - lo) / step) + 1)]


def _scale_bar(ax: Axes, x: float, y: float, length: float) -> None:
    """A black-and-white bar ``length`` metres long in 1 m blocks (0.5 m blocks for a 2 m bar)."""
    step = 0.5 if length <= 2 else 1.0
    n = math.ceil(length / step)
    for i in range(n):
        ax.add_patch(Rectangle((x + i * step, y), step, 0.12, facecolor="black" if i % 2 == 0 else "white",
                               edgecolor="black", linewidth=0.5, zorder=9))
    for v in (0.0, length / 2, length):
        ax.text(x + v, y - 0.08, f"{v:g}", fontsize=5.5, ha="center", va="top", zorder=9)
    ax.text(x + length + 0.2, y + 0.06, "m", fontsize=5.5, ha="left", va="center", zorder=9)
