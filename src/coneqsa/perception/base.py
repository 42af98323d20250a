"""The Annotator protocol: observation in, semantic record out (the paper's YOLO + VLM captioner)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from coneqsa.types import Observation, SemanticRecord

__all__ = ["Annotator"]


@runtime_checkable
class Annotator(Protocol):
    """Turns one observation into the semantic record stored in Group Memory.

    It must be deterministic given its seed and the sequence of observations it has seen since
    ``reset``. ``stream`` (given only to the second robot of a team and beyond) names the robot: its
    per-view noise is its own, what persists about the world's objects is the seed's.
    """

    def reset(self, *, seed: int | None = None, stream: int = 0) -> None: ...

    def annotate(self, obs: Observation) -> SemanticRecord: ...
