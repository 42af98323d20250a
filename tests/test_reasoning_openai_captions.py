"""The ``captions`` role on a loopback chat-completions server (pytest-httpserver): the view's image
travels as an image part, the reply becomes the room, caption and attributes of a semantic record,
and a failed or off-schema reply falls back to the label captioner; a replayed call sends nothing."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("openai")
pytest.importorskip("pytest_httpserver")

from werkzeug import Request, Response

from coneqsa.config.models import CacheSettings, ConeqsaConfig, RoleSettings
from coneqsa.perception.caption import LabelCaptioner
from coneqsa.perception.yolo import Captioner, YoloAnnotator
from coneqsa.reasoning.openai.backends import ModelBackends
from coneqsa.reasoning.openai.caller import CallSink
from coneqsa.reasoning.openai.render import data_block
from coneqsa.reasoning.openai.testing import completion, request_text
from coneqsa.types import Box, CameraIntrinsics, Detection, Observation, Pose

PATH = "/v1/chat/completions"
K = CameraIntrinsics(width=16, height=12)


def _obs(rgb: bool = True) -> Observation:
    img = np.zeros((12, 16, 3), dtype=np.uint8)
    img[2:6, 3:9] = (200, 20, 20)
    depth = np.full((12, 16), 2.0, dtype=np.float32)
    return Observation(3, Pose(1.0, 2.0, 0.0), depth, np.full((12, 16), -1, dtype=np.int32), K,
                       rgb=img if rgb else None)


DETS = (Detection("kettle", 0.9, (3.0, 2.0, 1.0), Box(2, 3, 6, 9), {}, 2.0),
        Detection("chair", 0.6, (3.0, 1.0, 0.5), Box(6, 0, 12, 4), {"color": "brown"}, 2.0))


def _models(url: str, *, retries: int = 1, cache: CacheSettings | None = None) -> ModelBackends:
    rs = RoleSettings(backend="openai", base_url=url, model="vlm", max_retries=retries)
    return ModelBackends(ConeqsaConfig(roles={"captions": rs}, cache=cache or CacheSettings()), sleep=lambda s: None)


def _describing(request: Request) -> Response:
    """A VLM that reads the detections from the data block and 'sees' a red kettle that is on."""
    data = data_block(request_text(request.get_json()))
    attrs = [{"color": "Red", "state": "on"} if d["label"] == "kettle" else {"color": None, "state": None}
             for d in data["detections"]]
    reply = {"room": "Kitchen", "caption": "A red kettle on the counter and a chair.", "attributes": attrs}
    return Response(json.dumps(completion(json.dumps(reply))), content_type="application/json")


def test_a_good_reply_describes_the_view_and_the_image_is_sent(httpserver):
    httpserver.expect_request(PATH, method="POST").respond_with_handler(_describing)
    sink = CallSink()
    cap = _models(httpserver.url_for("/v1")).captioner(sink)
    assert isinstance(cap, Captioner)
    room, text, attrs = cap.describe(_obs(), DETS)
    assert room == "kitchen" and text == "A red kettle on the counter and a chair."
    assert attrs == ({"color": "red", "state": "on"}, {})
    body = httpserver.log[0][0].get_json()
    assert body["response_format"]["json_schema"]["name"] == "view_description"
    assert body["response_format"]["json_schema"]["strict"] is True
    parts = body["messages"][-1]["content"]
    assert [p["type"] for p in parts] == ["text", "image_url"]
    assert parts[1]["image_url"]["url"].startswith("data:image/png;base64,")
    (record,) = sink.drain()
    assert record["role"] == "captions" and record["fallback"] is None and record["items"] == 2


@pytest.mark.parametrize(("reply", "fault"), [
    ({"room": "kitchen", "caption": "x", "attributes": []}, "off-schema"),  # one entry per detection missing
    ({"room": "", "caption": "x", "attributes": [{"color": None, "state": None}] * 2}, "off-schema"),
    ("a kitchen, I think", "malformed"),
])
def test_an_unusable_reply_falls_back_to_the_label_captioner(httpserver, reply, fault):
    content = reply if isinstance(reply, str) else json.dumps(reply)
    httpserver.expect_request(PATH).respond_with_json(completion(content))
    sink = CallSink()
    got = _models(httpserver.url_for("/v1")).captioner(sink).describe(_obs(), DETS)
    assert got == LabelCaptioner().describe(_obs(), DETS)
    assert got[0] == "" and got[2] == ({}, {"color": "brown"})  # no room named; attributes as detected
    (record,) = sink.drain()
    assert record["faults"] == (fault, fault) and record["fallback"] == fault


def test_a_dead_server_falls_back(httpserver):
    httpserver.expect_request(PATH).respond_with_json({"error": {"message": "down"}}, status=500)
    sink = CallSink()
    got = _models(httpserver.url_for("/v1"), retries=2).captioner(sink).describe(_obs(), DETS)
    assert got == LabelCaptioner().describe(_obs(), DETS)
    assert len(httpserver.log) == 3 and sink.drain()[0]["fallback"] == "500"


def test_a_view_without_rgb_is_described_without_a_request(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(_describing)
    got = _models(httpserver.url_for("/v1")).captioner(CallSink()).describe(_obs(rgb=False), DETS)
    assert got == LabelCaptioner().describe(_obs(rgb=False), DETS) and len(httpserver.log) == 0


def test_a_recorded_description_replays_without_a_request_and_the_image_keys_it(httpserver, tmp_path):
    httpserver.expect_request(PATH).respond_with_handler(_describing)
    url = httpserver.url_for("/v1")
    rec = _models(url, cache=CacheSettings(dir=tmp_path, mode="record")).captioner(CallSink())
    first = rec.describe(_obs(), DETS)
    sent = len(httpserver.log)
    replay_sink = CallSink()
    rep = _models(url, cache=CacheSettings(dir=tmp_path, mode="replay")).captioner(replay_sink)
    assert rep.describe(_obs(), DETS) == first and len(httpserver.log) == sent == 1
    other = _obs()
    other.rgb[0, 0] = (1, 2, 3)  # another image: another cache key, so a replay miss (no request)
    assert rep.describe(other, DETS) == LabelCaptioner().describe(other, DETS)
    assert [r["fallback"] for r in replay_sink.drain()] == [None, "cache-miss"] and len(httpserver.log) == 1


class _OneBox:
    """Answers like ultralytics' predict with one box around the kettle's pixels."""

    def predict(self, image: np.ndarray, **kwargs: object):
        arr = type("A", (), {})

        def wrap(a):
            x = arr()
            x.cpu = lambda: x
            x.numpy = lambda: np.asarray(a, dtype=float)
            return x

        boxes = type("B", (), {})()
        boxes.xyxy, boxes.conf, boxes.cls = wrap([[3, 2, 9, 6]]), wrap([0.8]), wrap([0])
        result = type("R", (), {})()
        result.boxes, result.names = boxes, {0: "kettle"}
        return [result]


def test_the_yolo_annotator_takes_room_caption_and_attributes_from_the_captions_role(httpserver):
    httpserver.expect_request(PATH).respond_with_handler(_describing)
    cap = _models(httpserver.url_for("/v1")).captioner(CallSink())
    ann = YoloAnnotator("unused.pt", model=_OneBox(), captioner=cap)
    rec = ann.annotate(_obs())
    assert rec.room == "kitchen" and rec.caption.startswith("A red kettle")
    assert [(d.label, d.attributes) for d in rec.detections] == [("kettle", {"color": "red", "state": "on"})]


def test_a_symbolic_captions_role_gives_no_captioner():
    rs = RoleSettings(backend="openai", base_url="http://127.0.0.1:9/v1", model="m")
    models = ModelBackends(ConeqsaConfig(roles={"answering": rs}))
    assert models.captioner(CallSink()) is None
