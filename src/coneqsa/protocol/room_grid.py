"""The Planner's room segments as they travel: a grid of room labels, run-length coded (docs/design.md §5a).

Group Memory reads it to place each remembered object in the room whose segment holds it, rather than
in the room the camera stood in when it saw the object (a view through a door names the wrong room).
"""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, Field, model_validator

from coneqsa.protocol.envelope import WIRE_CONFIG

__all__ = ["RoomGrid", "room_at", "rooms_at"]


class RoomGrid(BaseModel):
    """Room labels over a box of the agent's map: cell ``(i, j)`` (i along world x) covers the square of
    side ``resolution`` whose lower-left corner is ``origin + (i, j) * resolution``. ``runs`` holds pairs
    (label index + 1, 0 for no room; run length) over the cells in row-major order of ``shape``."""

    model_config = WIRE_CONFIG

    origin: tuple[float, float]
    resolution: float = Field(gt=0)
    shape: tuple[int, int]
    labels: tuple[str, ...]
    runs: tuple[int, ...]

    @model_validator(mode="after")
    def _check(self) -> RoomGrid:
        runs = np.asarray(self.runs, dtype=np.int64)
        if len(runs) % 2 or int(runs[1::2].sum()) != self.shape[0] * self.shape[1]:
            raise ValueError(f"runs must be (label, length) pairs covering shape {self.shape}")
        values, lengths = runs[0::2], runs[1::2]
        if len(runs) and (values.min() < 0 or values.max() > len(self.labels) or lengths.min() <= 0):
            raise ValueError(f"a run's label is outside 0..{len(self.labels)} or its length is not positive")
        return self

    @classmethod
    def encode(cls, origin: tuple[float, float], resolution: float, grid: np.ndarray,
               labels: tuple[str, ...]) -> RoomGrid:
        """From a grid of indices into ``labels`` (-1: no room); built valid, so not checked again (a
        grid that arrives over a wire is)."""
        flat = np.asarray(grid, dtype=np.int64).ravel() + 1
        if flat.size == 0:
            return cls(origin=origin, resolution=resolution, shape=grid.shape, labels=labels, runs=())
        starts = np.flatnonzero(np.concatenate(([True], flat[1:] != flat[:-1])))
        lengths = np.diff(np.append(starts, flat.size))
        runs = np.column_stack((flat[starts], lengths)).ravel()
        return cls.model_construct(origin=(float(origin[0]), float(origin[1])), resolution=float(resolution),
                                   shape=(int(grid.shape[0]), int(grid.shape[1])), labels=tuple(labels),
                                   runs=tuple(runs.tolist()))

    def decode(self) -> np.ndarray:
        """The grid of indices into ``labels`` (-1: no room)."""
        values = np.asarray(self.runs[0::2], dtype=np.int16) - 1
        return np.repeat(values, np.asarray(self.runs[1::2], dtype=np.int64)).reshape(self.shape)


def room_at(grid: RoomGrid, cells: np.ndarray, x: float, y: float) -> str | None:
    """The room of world point (x, y) on ``grid`` (``cells``: its ``decode()``), None outside it or in no room."""
    return rooms_at(grid, cells, np.array([[x, y]], dtype=np.float64))[0]


def rooms_at(grid: RoomGrid, cells: np.ndarray, points: np.ndarray) -> list[str | None]:
    """``room_at`` for many (x, y) points at once (N x 2)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    i = np.floor((pts[:, 0] - grid.origin[0]) / grid.resolution).astype(np.int64)
    j = np.floor((pts[:, 1] - grid.origin[1]) / grid.resolution).astype(np.int64)
    inside = (i >= 0) & (i < grid.shape[0]) & (j >= 0) & (j < grid.shape[1])
    k = np.full(len(pts), -1, dtype=np.int64)
    k[inside] = cells[i[inside], j[inside]]
    return [grid.labels[v] if v >= 0 else None for v in k.tolist()]
