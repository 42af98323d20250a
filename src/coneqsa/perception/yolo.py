"""A YOLO ``Annotator``: ultralytics boxes and labels on the observation's RGB, 3D centres from depth.

The weights come from a local file only; nothing is downloaded (``YOLO_OFFLINE`` and
``YOLO_AUTOINSTALL=false`` are set before ultralytics is first imported, unless the user set them).
Captions, room types and attributes come from an optional ``Captioner`` (the VLM captions role);
without one the room is unknown and the caption lists the labels. Needs ``pip install 'coneqsa[yolo]'``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from coneqsa.errors import BackendUnavailableError, Problem, ValidationError
from coneqsa.perception.backproject import backproject_box
from coneqsa.types import Box, Detection, Observation, SemanticRecord

__all__ = ["Captioner", "YoloAnnotator", "load_yolo"]


@runtime_checkable
class Captioner(Protocol):
    """Names the room of a view, captions it, and gives each detection's attributes (colour, state)."""

    def describe(self, obs: Observation,
                 detections: tuple[Detection, ...]) -> tuple[str, str, tuple[dict[str, str], ...]]:
        """(room, caption, one attribute dict per detection, in order)."""
        ...


def load_yolo(weights: str | Path) -> Any:
    """An ultralytics ``YOLO`` model from a local ``.pt`` file; a clear error when the file is missing."""
    path = Path(weights)
    if not path.is_file():
        raise ValidationError("YOLO weights not found",
                              [Problem("YoloAnnotator", "weights", f"file not found: {path}")])
    os.environ.setdefault("YOLO_OFFLINE", "true")
    os.environ.setdefault("YOLO_AUTOINSTALL", "false")
    try:
        from ultralytics import YOLO
    except ImportError as exc:
        raise BackendUnavailableError("yolo annotator", "yolo", str(exc)) from None
    return YOLO(str(path), task="detect")


def _pixel_box(xyxy: np.ndarray, height: int, width: int) -> Box:
    x0, y0, x1, y1 = (float(v) for v in xyxy)
    return Box(max(0, math.floor(y0)), max(0, math.floor(x0)), min(height, math.ceil(y1)), min(width, math.ceil(x1)))


def _core(box: Box, fraction: float = 0.5) -> Box:
    """The central part of a box, where depth more likely hits the object than the background."""
    dr = round((box.row1 - box.row0) * (1 - fraction) / 2)
    dc = round((box.col1 - box.col0) * (1 - fraction) / 2)
    return Box(box.row0 + dr, box.col0 + dc, max(box.row0 + dr + 1, box.row1 - dr),
               max(box.col0 + dc + 1, box.col1 - dc))


class YoloAnnotator:
    """Detections with label, confidence, pixel box and a back-projected world centre per view.

    ``labels`` renames detector classes to the benchmark's vocabulary (e.g. ``{"dining table": "table"}``);
    classes mapped to ``""`` are dropped. A box whose core has no valid depth is dropped, since its
    position would be a guess. Inference is deterministic, so ``reset``'s seed changes nothing.
    """

    def __init__(self, weights: str | Path, *, confidence: float = 0.25, device: str = "cpu", image_size: int = 640,
                 labels: Mapping[str, str] | None = None, captioner: Captioner | None = None,
                 model: Any | None = None) -> None:
        self._model = model if model is not None else load_yolo(weights)
        self.confidence = float(confidence)
        self.device = device
        self.image_size = int(image_size)
        self.labels = dict(labels or {})
        self.captioner = captioner

    def reset(self, *, seed: int | None = None, stream: int = 0) -> None:
        return None

    def _detect(self, obs: Observation) -> tuple[Detection, ...]:
        if obs.rgb is None:
            raise ValidationError("no image to detect on", [Problem(
                "YoloAnnotator.annotate", "observation.rgb",
                "the YOLO annotator needs RGB; this environment gives none")])
        bgr = np.ascontiguousarray(obs.rgb[..., ::-1])  # ultralytics takes numpy images as OpenCV BGR
        (result,) = self._model.predict(bgr, conf=self.confidence, device=self.device, imgsz=self.image_size,
                                        verbose=False)
        boxes = result.boxes
        xyxy = boxes.xyxy.cpu().numpy()
        conf = boxes.conf.cpu().numpy()
        cls = boxes.cls.cpu().numpy().astype(int)
        h, w = obs.depth.shape
        out = []
        for k in np.argsort(-conf, kind="stable"):
            name = str(result.names[int(cls[k])])
            label = self.labels.get(name, name)
            if not label:
                continue
            box = _pixel_box(xyxy[k], h, w)
            if box.area == 0:
                continue
            pos = backproject_box(obs.depth, _core(box), obs.intrinsics, obs.pose)
            if pos is None:
                continue
            dist = math.hypot(pos[0] - obs.pose.x, pos[1] - obs.pose.y)
            out.append(Detection(label, float(min(1.0, max(0.0, conf[k]))), pos, box, {}, dist))
        return tuple(out)

    def annotate(self, obs: Observation) -> SemanticRecord:
        dets = self._detect(obs)
        if self.captioner is None:
            labels = sorted({d.label for d in dets})
            caption = f"a view with {', '.join(labels)}" if labels else "a view with nothing recognised"
            return SemanticRecord(obs.step, obs.pose, "", caption, dets)
        room, caption, attrs = self.captioner.describe(obs, dets)
        if len(attrs) != len(dets):
            raise ValidationError("captioner reply does not match the detections", [Problem(
                "YoloAnnotator.annotate", "attributes", f"{len(attrs)} entries for {len(dets)} detections")])
        dets = tuple(Detection(d.label, d.confidence, d.position, d.box, dict(a), d.distance_m)
                     for d, a in zip(dets, attrs, strict=True))
        return SemanticRecord(obs.step, obs.pose, room, caption, dets)
