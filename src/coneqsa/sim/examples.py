"""Hand-made houses small enough to reason about by eye, for demos, tests and benchmarks."""

from __future__ import annotations

from coneqsa.sim.spec import DoorSpec, ObjectSpec, RoomSpec, SceneSpec

__all__ = ["kitchen_house"]


def _obj(oid: str, cat: str, room: str, xy: tuple[float, float], size: tuple[float, float], h: float,
         **kw: str) -> ObjectSpec:
    return ObjectSpec(id=oid, category=cat, room=room, position=xy, size=size, height=h, **kw)


def kitchen_house(stove_on: bool = True) -> SceneSpec:
    """A hallway (0-10 x 0-2) with the kitchen's door at (1.5, 2), a metre from a start at (1.5, 1); a living
    room, a bedroom and a bathroom off the same hallway. The stove is in the kitchen, on or off."""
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
