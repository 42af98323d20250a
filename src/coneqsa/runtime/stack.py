"""The body and memory backends a ``coneqsa.toml`` chooses: the environment, the annotator, the embedder.

Built once per process by ``runtime.embedded.Toolkit`` (a MiniLM or CLIP model, YOLO weights and a
Habitat simulator are slow to load) and shared by its episodes. Without a config, or with the
defaults (``builtin``, ``simulated``, ``hashing``), runs are exactly those of the embedded defaults.
Which annotator profile runs: a method that fixes its own (the oracle's ``perfect``, the floors'
``none``) keeps it; else ``annotator.profile`` in the file when it names one; else ``--perception``.
A file profile and a ``--perception`` other than the default that disagree are refused
(``run_profile``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from coneqsa.config.models import ConeqsaConfig, EmbedderSettings, EnvironmentSettings
from coneqsa.errors import Problem, ValidationError
from coneqsa.memory.retriever import TextEmbedder
from coneqsa.perception.base import Annotator
from coneqsa.perception.simulated import PerceptionMemo, annotator_factory
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import CameraIntrinsics

__all__ = ["DEFAULT_PROFILE", "CountingEmbedder", "Stack", "build_embedder", "build_environment", "run_profile"]

#: ``--perception``'s default: the run profile a file's ``annotator.profile`` overrides.
DEFAULT_PROFILE = "realistic"

AnnotatorFactory = Callable[[SceneSpec, int], Annotator]


def run_profile(config: ConeqsaConfig | None, perception: str | None = None) -> str:
    """The perception profile of a run: the file's ``annotator.profile`` unless it says ``default``,
    else ``perception`` (None: not given, ``realistic``); raises when both name a profile and they differ
    (one line, both named). ``realistic``, ``--perception``'s default, counts as not given."""
    if config is None or config.annotator.profile == "default":
        return perception or DEFAULT_PROFILE
    wanted = config.annotator.profile
    if perception not in (None, DEFAULT_PROFILE, wanted):
        raise ValidationError("perception profile given twice", [Problem(
            "config", "annotator.profile", f"{wanted!r} disagrees with --perception {perception}; drop one "
            "(the file's profile runs when --perception is left out)")])
    return wanted


def build_environment(settings: EnvironmentSettings | None) -> Any:
    """A fresh environment of ``settings`` (None: the built-in simulator with its own camera)."""
    from coneqsa.sim.household import HouseholdEnv

    if settings is None or settings.kind == "builtin":
        if settings is None:
            return HouseholdEnv()
        base = CameraIntrinsics()
        intr = CameraIntrinsics(width=settings.width or base.width, height=settings.height or base.height,
                                hfov_deg=settings.hfov_deg or base.hfov_deg,
                                height_m=settings.camera_height_m or base.height_m)
        return HouseholdEnv(intr) if intr != base else HouseholdEnv()
    from coneqsa.envs.habitat import HabitatEnv, HabitatSettings

    given = {k: v for k, v in (("width", settings.width), ("height", settings.height),
                               ("hfov_deg", settings.hfov_deg), ("camera_height_m", settings.camera_height_m),
                               ("tilt_deg", settings.tilt_deg), ("max_step_m", settings.max_step_m))
             if v is not None}
    return HabitatEnv(HabitatSettings(scene_dir=settings.scene_dir, semantic=settings.semantic,
                                      gpu_device_id=settings.gpu_device_id, **given))


def build_embedder(settings: EmbedderSettings | None) -> TextEmbedder | None:
    """The retrieval embedder of ``settings``; None for ``hashing`` (Group Memory's own default)."""
    if settings is None or settings.kind == "hashing":
        return None
    if settings.kind == "minilm":
        from coneqsa.memory.embedders.minilm import MiniLMEmbedder

        return MiniLMEmbedder(settings.model_dir, device=settings.device)
    from coneqsa.memory.embedders.clip import ClipEmbedder

    if settings.checkpoint is None:
        raise ValidationError("no CLIP checkpoint", [Problem(
            "config", "embedder.checkpoint", "required for kind 'clip' (a local open_clip checkpoint)")])
    return ClipEmbedder(settings.checkpoint, arch=settings.arch, device=settings.device)


class CountingEmbedder:
    """An episode's view of the process's embedder: counts the texts it embeds into ``calls`` under
    ``key`` (``embedded:<kind>``), so each episode record shows that its retrieval ran on that model."""

    def __init__(self, inner: TextEmbedder, calls: Any, key: str) -> None:
        self.inner, self.calls, self.key, self.dim = inner, calls, key, inner.dim

    def embed(self, texts: list[str]) -> Any:
        self.calls.add(self.key, len(texts))
        return self.inner.embed(texts)

    def __getattr__(self, name: str) -> Any:  # e.g. ClipEmbedder.embed_images
        return getattr(self.inner, name)


@dataclass(frozen=True, slots=True)
class Stack:
    """The process's body and memory backends for one config: how to make each episode's annotator
    and environment, and the shared embedder (None: hashing)."""

    config: ConeqsaConfig | None
    embedder: TextEmbedder | None
    yolo_model: Any = None

    @classmethod
    def build(cls, config: ConeqsaConfig | None) -> Stack:
        """Load what the config names (the embedder, YOLO's weights) once; None: the defaults."""
        if config is None:
            return cls(None, None)
        yolo = None
        if config.annotator.kind == "yolo":
            from coneqsa.perception.yolo import load_yolo

            if config.annotator.weights is None:
                raise ValidationError("no YOLO weights", [Problem("config", "annotator.weights",
                                                                  "required for kind 'yolo' (a local .pt file)")])
            yolo = load_yolo(config.annotator.weights)
        elif config.annotator.kind == "vlm":
            from coneqsa.config.loader import VLM_UNAVAILABLE

            raise ValidationError("no VLM annotator", [Problem("config", "annotator.kind", VLM_UNAVAILABLE)])
        return cls(config, build_embedder(config.embedder), yolo)

    @property
    def annotator_kind(self) -> str:
        return "simulated" if self.config is None else self.config.annotator.kind

    def episode_embedder(self, calls: Any) -> TextEmbedder | None:
        """The embedder of one episode's Group Memory, counting into ``calls`` (None: hashing, uncounted)."""
        if self.embedder is None or self.config is None:
            return None
        return CountingEmbedder(self.embedder, calls, f"embedded:{self.config.embedder.kind}")

    def environment(self) -> Any:
        return build_environment(None if self.config is None else self.config.environment)

    def annotator(self, method: Any, perception: str = DEFAULT_PROFILE,
                  captioner: Any = None, memo: PerceptionMemo | None = None) -> AnnotatorFactory:
        """The annotator factory of ``method`` (a method with ``agent`` settings) on a run of ``perception``
        (see the module docstring);
        ``captioner``: the YOLO annotator's captions (default ``LabelCaptioner``); ``memo``: the simulated
        annotators' shared per-scene and per-view work."""
        if self.annotator_kind == "simulated":
            return annotator_factory(method.agent.perception_profile(run_profile(self.config, perception)), memo)
        from coneqsa.perception.caption import LabelCaptioner
        from coneqsa.perception.yolo import YoloAnnotator

        ann = self.config.annotator  # type: ignore[union-attr]
        model, cap = self.yolo_model, captioner if captioner is not None else LabelCaptioner()
        return lambda _scene, _seed: YoloAnnotator(ann.weights or "", confidence=ann.confidence, device=ann.device,
                                                    captioner=cap, model=model)
