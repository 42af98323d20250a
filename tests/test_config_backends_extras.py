"""The clip and yolo choices of ``coneqsa.toml`` build the real adapters (where those extras are installed):
an episode's retrieval runs on CLIP, and each episode's YOLO annotator shares the process's one model."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from coneqsa.config import ConeqsaConfig, load_config
from coneqsa.config.models import AnnotatorSettings
from coneqsa.dataset.generator import generate_dataset
from coneqsa.methods import method as get_method
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.runtime.stack import Stack

HAVE_OPEN_CLIP = importlib.util.find_spec("open_clip") is not None
HAVE_ULTRALYTICS = importlib.util.find_spec("ultralytics") is not None


@pytest.mark.skipif(not HAVE_OPEN_CLIP, reason="open_clip is not installed (the clip extra needs torchvision)")
def test_a_clip_config_runs_an_episode_whose_retrieval_embeds_on_clip(tmp_path: Path) -> None:
    import open_clip
    import torch

    from coneqsa.memory.embedders.clip import ClipEmbedder

    torch.manual_seed(0)
    torch.save(open_clip.create_model("ViT-B-32", pretrained=None).state_dict(), tmp_path / "clip.pt")
    (tmp_path / "c.toml").write_text('[embedder]\nkind = "clip"\narch = "ViT-B-32"\ncheckpoint = "clip.pt"\n')
    kit = Toolkit(load_config(tmp_path / "c.toml"))
    assert isinstance(kit.stack.embedder, ClipEmbedder)
    sc = generate_dataset("test", n_scenes=1, seed=4).scenarios[0]
    result = run_scenario(sc, get_method("coneqsa"), toolkit=kit)
    assert result.model_calls.get("embedded:clip", 0) > 0
    assert any(e.type == "answered" for e in result.events)


@pytest.mark.skipif(not HAVE_ULTRALYTICS, reason="ultralytics is not installed (the yolo extra needs torchvision)")
def test_a_yolo_config_gives_each_episode_an_annotator_on_the_process_model(tmp_path: Path) -> None:
    from ultralytics import YOLO

    from coneqsa.perception.caption import LabelCaptioner
    from coneqsa.perception.yolo import YoloAnnotator

    weights = tmp_path / "yolo11n-random.pt"
    YOLO("yolo11n.yaml").save(str(weights))
    # Built past the loader, which refuses yolo on the built-in environment (it renders no RGB).
    stack = Stack.build(ConeqsaConfig(annotator=AnnotatorSettings(kind="yolo", weights=weights, confidence=0.5)))
    method = get_method("coneqsa")
    a, b = stack.annotator(method)(None, 0), stack.annotator(method)(None, 1)  # type: ignore[arg-type]
    assert isinstance(a, YoloAnnotator) and isinstance(b, YoloAnnotator)
    assert a._model is b._model and a is not b  # one model, loaded once by the stack
    assert a.confidence == 0.5 and isinstance(a.captioner, LabelCaptioner)
    assert stack.episode_embedder(object()) is None  # hashing: Group Memory's own default
