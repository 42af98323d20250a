"""The agent's own beliefs of how big things are and what they stand on.

A small thing is only seen from nearby and a large one's centroid wanders with the part in view, so the
reasoner and Group Memory need sizes; a thing is found on its usual supports, so the explorer values a
support it sees. Those are world facts, which the world's vocabulary (``data/household.toml``) states for
the houses it builds and the agent must not read. The default belief is package data
(``data/objects_minilm.json``) built offline by ``scripts/build_object_beliefs.py`` from MiniLM name
embeddings, calibrated on general-knowledge facts written in that script (none read from the
vocabulary's sizes or placements); it errs as a language model does (``benchmarks/object_beliefs.py``
prints how far it is from the world's). ``ObjectBeliefs.from_tables`` takes a belief from another source.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from types import MappingProxyType
from typing import Any

from coneqsa.errors import Problem, ValidationError

__all__ = ["DATA_FILE", "ObjectBeliefs", "shipped_object_beliefs"]

#: The shipped belief, in the package's data folder.
DATA_FILE = "objects_minilm.json"
_WHERE = f"coneqsa/data/{DATA_FILE}"


def _size_problems(where: str, sizes: Mapping[str, Any]) -> list[Problem]:
    out = []
    for thing, dims in sizes.items():
        ok = (isinstance(dims, list | tuple) and len(dims) == 2
              and all(isinstance(v, int | float) and math.isfinite(v) and v > 0 for v in dims))
        if not ok:
            out.append(Problem(where, f"sizes.{thing}", f"must be [footprint, height] in metres > 0, got {dims!r:.60}"))
    return out


def _support_problems(where: str, supports: Mapping[str, Any]) -> list[Problem]:
    out = []
    for thing, row in supports.items():
        if not isinstance(row, Mapping):
            out.append(Problem(where, f"supports.{thing}", f"must be a table support -> probability, got {row!r:.60}"))
            continue
        for label, p in row.items():
            if not (isinstance(p, int | float) and 0.0 <= p <= 1.0):
                out.append(Problem(where, f"supports.{thing}.{label}", f"must be a probability in [0, 1], got {p!r}"))
    return out


@dataclass(frozen=True, slots=True)
class ObjectBeliefs:
    """Believed ``sizes`` (thing -> (footprint, height) in metres: the longest horizontal side and the
    height) and ``supports`` (thing -> label -> the chance the thing is usually found standing on it; a
    label the table does not list: 0). Names are compared lowercased."""

    sizes: Mapping[str, tuple[float, float]]
    supports: Mapping[str, Mapping[str, float]]

    @classmethod
    def default(cls) -> ObjectBeliefs:
        """The shipped belief (``data/objects_minilm.json``, built from MiniLM): no model needed."""
        return shipped_object_beliefs()

    @classmethod
    def from_tables(cls, sizes: Mapping[str, Any], supports: Mapping[str, Any],
                    where: str = "ObjectBeliefs") -> ObjectBeliefs:
        """A belief from any source; every bad entry is reported, naming it (``ValidationError``)."""
        problems = _size_problems(where, sizes) + _support_problems(where, supports)
        if problems:
            raise ValidationError("invalid object beliefs", problems)
        frozen_sizes = {str(t).strip().lower(): (float(d[0]), float(d[1])) for t, d in sizes.items()}
        frozen_supports = {str(t).strip().lower(): MappingProxyType({str(s).strip().lower(): float(p)
                                                                     for s, p in row.items()})
                           for t, row in supports.items()}
        return cls(MappingProxyType(frozen_sizes), MappingProxyType(frozen_supports))

    def knows_size(self, thing: str | None) -> bool:
        return thing is not None and thing in self.sizes

    def largest(self, thing: str | None, default: float) -> float:
        """The thing's largest believed side (m), ``default`` for a thing the table does not know."""
        dims = self.sizes.get(thing or "")
        return max(dims) if dims is not None else default

    def footprint(self, thing: str | None, default: float) -> float:
        """The thing's longest believed horizontal side (m), ``default`` when unknown."""
        dims = self.sizes.get(thing or "")
        return dims[0] if dims is not None else default

    def height(self, thing: str | None, default: float) -> float:
        """The thing's believed height (m), ``default`` when unknown."""
        dims = self.sizes.get(thing or "")
        return dims[1] if dims is not None else default

    def support(self, thing: str | None, label: str) -> float:
        """The chance ``thing`` is usually found standing on a ``label`` (0 when the table lists no such support)."""
        row = self.supports.get(thing or "")
        return row.get(label, 0.0) if row is not None else 0.0


@functools.cache
def shipped_object_beliefs() -> ObjectBeliefs:
    """The shipped file, read and checked once per process."""
    text = (resources.files("coneqsa") / "data" / DATA_FILE).read_text(encoding="utf-8")
    body = json.loads(text)
    missing = [Problem(_WHERE, key, "missing") for key in ("header", "sizes", "supports")
               if not isinstance(body.get(key), dict)]
    if missing:
        raise ValidationError("invalid object beliefs", missing)
    return ObjectBeliefs.from_tables(body["sizes"], body["supports"], _WHERE)
