"""The backends a ``coneqsa.toml`` can choose, in one table: what each kind needs installed and what builds it.

Each ``(section, kind)`` names the modules it imports (``config check`` reports a missing one with
``install``, before any work) and the function that builds it from its settings section, as a dotted
path imported only when used (``runtime.stack``). A kind with no builder is refused with ``refused``.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Final

__all__ = ["BACKENDS", "Backend", "backend"]


@dataclass(frozen=True, slots=True)
class Backend:
    section: str
    kind: str
    build: str = ""
    needs: tuple[str, ...] = ()
    install: str = ""
    refused: str = ""

    def builder(self) -> Callable[..., Any]:
        """The function that builds this backend from its settings (imported now)."""
        module, _, name = self.build.partition(":")
        return getattr(importlib.import_module(module), name)


_STACK = "coneqsa.runtime.stack"

BACKENDS: Final[dict[tuple[str, str], Backend]] = {(b.section, b.kind): b for b in (
    Backend("environment", "builtin", f"{_STACK}:builtin_environment"),
    Backend("environment", "habitat", f"{_STACK}:habitat_environment", ("habitat_sim", "quaternion"),
            "habitat-sim 0.3.x from conda (README, 'The paper's stack'), then pip install 'coneqsa[habitat]'; or "
            "habitat-sim 0.2.2 on the CPU in a Debian 13 root: scripts/habitat/real_sim.sh"),
    Backend("embedder", "hashing", f"{_STACK}:hashing_embedder"),
    Backend("embedder", "minilm", f"{_STACK}:minilm_embedder", ("sentence_transformers",),
            "pip install 'coneqsa[minilm]'"),
    Backend("embedder", "clip", f"{_STACK}:clip_embedder", ("open_clip", "torch"), "pip install 'coneqsa[clip]'"),
    Backend("annotator", "simulated", f"{_STACK}:simulated_annotator"),
    Backend("annotator", "yolo", f"{_STACK}:yolo_annotator", ("ultralytics",), "pip install 'coneqsa[yolo]'"),
    Backend("annotator", "vlm", refused="'vlm' (a VLM as the whole annotator, no detector) has no adapter yet; use "
            "'yolo' with roles.captions on a model, or 'simulated'"),
)}


def backend(section: str, kind: str) -> Backend:
    """The backend of ``section`` called ``kind`` (the settings models only admit known kinds)."""
    return BACKENDS[(section, kind)]
