"""The ``captions`` role on a vision-language model: one observation's image and detections in, the
room type, a caption and each detection's attributes (colour, state) out.

It is a ``Captioner`` (``perception.yolo``), so the YOLO annotator can use it. The image goes as a
PNG image part and its content hash enters the cache key, like the retrieved views of the other
roles; the detections travel as text and as the JSON data block. A reply that stays unusable after
the retries (or an observation without RGB, which a VLM cannot describe: no request is sent) is
answered by the fallback captioner (default ``LabelCaptioner``), and the call's record says why.
"""

from __future__ import annotations

import base64
import hashlib
import io

import numpy as np

from coneqsa.perception.caption import LabelCaptioner
from coneqsa.perception.yolo import Captioner
from coneqsa.reasoning.openai.caller import CallSink, RoleCaller
from coneqsa.reasoning.openai.errors import ModelReplyError
from coneqsa.reasoning.openai.render import Rendered, rendered
from coneqsa.reasoning.openai.schemas import CaptionReply, parse_reply
from coneqsa.types import Detection, Observation

__all__ = ["OpenAICaptioner", "image_part"]

Description = tuple[str, str, tuple[dict[str, str], ...]]


def image_part(rgb: np.ndarray) -> tuple[dict, str]:
    """An RGB image (uint8 HxWx3) as a chat image part (PNG data URL), and the hash of its content."""
    from PIL import Image

    arr = np.ascontiguousarray(rgb, dtype=np.uint8)
    digest = hashlib.sha256(arr.tobytes() + repr(arr.shape).encode()).hexdigest()
    buf = io.BytesIO()
    Image.fromarray(arr).save(buf, format="PNG")
    url = "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode()
    return {"type": "image_url", "image_url": {"url": url}}, digest


def _request(obs: Observation, rgb: np.ndarray, detections: tuple[Detection, ...]) -> Rendered:
    listing = "\n".join(f"{i}. {d.label} (confidence {d.confidence:.2f}) box rows {d.box.row0}-{d.box.row1}, "
                        f"columns {d.box.col0}-{d.box.col1}" for i, d in enumerate(detections))
    text = (f"View at step {obs.step}, image {obs.intrinsics.width}x{obs.intrinsics.height}.\n"
            f"Detected objects:\n{listing or 'none'}")
    data = {"step": obs.step, "detections": [
        {"label": d.label, "confidence": round(d.confidence, 4),
         "box": [d.box.row0, d.box.col0, d.box.row1, d.box.col1]} for d in detections]}
    msg = rendered(text, data)
    part, digest = image_part(rgb)
    return Rendered(msg.text, (part,), (digest,))


class OpenAICaptioner:
    """``describe`` through the captions role's model; ``fallback`` answers calls that fail."""

    def __init__(self, caller: RoleCaller, sink: CallSink, fallback: Captioner | None = None) -> None:
        self.caller, self.sink = caller, sink
        self.fallback: Captioner = fallback if fallback is not None else LabelCaptioner()

    def describe(self, obs: Observation, detections: tuple[Detection, ...]) -> Description:
        dets = tuple(detections)
        if obs.rgb is None:
            return self.fallback.describe(obs, dets)

        def validate(reply: str) -> Description:
            got = parse_reply(reply, CaptionReply)
            if len(got.attributes) != len(dets):
                raise ModelReplyError(f"{len(got.attributes)} attribute entries for {len(dets)} detections",
                                      "off-schema")
            attrs = tuple({k: v.strip().lower() for k, v in (("color", a.color), ("state", a.state))
                           if v and v.strip()} for a in got.attributes)
            return got.room.strip().lower(), got.caption.strip(), attrs

        value = self.caller.call(_request(obs, obs.rgb, dets), len(dets), validate, self.sink)
        return value if value is not None else self.fallback.describe(obs, dets)
