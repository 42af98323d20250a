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

from coneqsa.config.backends import backend
from coneqsa.config.models import AnnotatorSettings, ConeqsaConfig, EmbedderSettings, EnvironmentSettings
from coneqsa.errors import Problem, ValidationError
from coneqsa.memory.retriever import TextEmbedder
from coneqsa.perception.base import Annotator
from coneqsa.perception.simulated import PerceptionMemo, annotator_factory
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import CameraIntrinsics

__all__ = ["DEFAULT_PROFILE", "CountingEmbedder", "Stack", "build_embedder", "build_environment", "builtin_environment",
           "clip_embedder", "habitat_environment", "hashing_embedder", "minilm_embedder", "run_profile",
           "simulated_annotator", "yolo_annotator"]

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
    """A fresh environment of ``settings`` (None: the built-in simulator with its own camera), built by
    the backend its kind names (``config.backends``)."""
    return backend("environment", "builtin" if settings is None else settings.kind).builder()(settings)


def build_embedder(settings: EmbedderSettings | None) -> TextEmbedder | None:
    """The retrieval embedder of ``settings``; None for ``hashing`` (Group Memory's own default)."""
    return backend("embedder", "hashing" if settings is None else settings.kind).builder()(settings)


# ------------------------------------------------------- the builders ``config.backends`` names
def builtin_environment(settings: EnvironmentSettings | None) -> Any:
    from coneqsa.sim.household import HouseholdEnv

    if settings is None:
        return HouseholdEnv()
    base = CameraIntrinsics()
    intr = CameraIntrinsics(width=settings.width or base.width, height=settings.height or base.height,
                            hfov_deg=settings.hfov_deg or base.hfov_deg,
                            height_m=settings.camera_height_m or base.height_m)
    return HouseholdEnv(intr) if intr != base else HouseholdEnv()


def habitat_environment(settings: EnvironmentSettings) -> Any:
    from coneqsa.envs.habitat import HabitatEnv, HabitatSettings

    given = {k: v for k, v in (("width", settings.width), ("height", settings.height),
                               ("hfov_deg", settings.hfov_deg), ("camera_height_m", settings.camera_height_m),
                               ("tilt_deg", settings.tilt_deg), ("max_step_m", settings.max_step_m))
             if v is not None}
    return HabitatEnv(HabitatSettings(scene_dir=settings.scene_dir, semantic=settings.semantic,
                                      gpu_device_id=settings.gpu_device_id, **given))


def hashing_embedder(settings: EmbedderSettings | None) -> None:
    return None  # Group Memory's own default, shared through the Toolkit


def minilm_embedder(settings: EmbedderSettings) -> TextEmbedder:
    from coneqsa.memory.embedders.minilm import MiniLMEmbedder

    return MiniLMEmbedder(settings.model_dir, device=settings.device)


def clip_embedder(settings: EmbedderSettings) -> TextEmbedder:
    from coneqsa.memory.embedders.clip import ClipEmbedder

    if settings.checkpoint is None:
        raise ValidationError("no CLIP checkpoint", [Problem(
            "config", "embedder.checkpoint", "required for kind 'clip' (a local open_clip checkpoint)")])
    return ClipEmbedder(settings.checkpoint, arch=settings.arch, device=settings.device)


#: An annotator backend, loaded: (the episode's profile, the simulated memo, a captioner) -> its factory.
Annotators = Callable[[str, "PerceptionMemo | None", Any], AnnotatorFactory]


def simulated_annotator(settings: AnnotatorSettings | None) -> Annotators:
    return lambda profile, memo, _captioner: annotator_factory(profile, memo)


def yolo_annotator(settings: AnnotatorSettings) -> Annotators:
    """The YOLO weights loaded once; each episode's annotator shares them (captions: the captions role's
    model when the config puts it on one, else ``LabelCaptioner``)."""
    from coneqsa.perception.caption import LabelCaptioner
    from coneqsa.perception.yolo import YoloAnnotator, load_yolo

    if settings.weights is None:
        raise ValidationError("no YOLO weights", [Problem("config", "annotator.weights",
                                                          "required for kind 'yolo' (a local .pt file)")])
    model = load_yolo(settings.weights)

    def make(_profile: str, _memo: PerceptionMemo | None, captioner: Any) -> AnnotatorFactory:
        cap = captioner if captioner is not None else LabelCaptioner()
        return lambda _scene, _seed: YoloAnnotator(settings.weights or "", confidence=settings.confidence,
                                                    device=settings.device, captioner=cap, model=model)

    return make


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
    annotators: Annotators

    @classmethod
    def build(cls, config: ConeqsaConfig | None) -> Stack:
        """Load what the config names (the embedder, the annotator's weights) once; None: the defaults."""
        if config is None:
            return cls(None, None, simulated_annotator(None))
        chosen = backend("annotator", config.annotator.kind)
        if chosen.refused:
            raise ValidationError(f"no {chosen.kind} annotator", [Problem("config", "annotator.kind", chosen.refused)])
        return cls(config, build_embedder(config.embedder), chosen.builder()(config.annotator))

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
        (see the module docstring); ``captioner``: the YOLO annotator's captions (default
        ``LabelCaptioner``); ``memo``: the simulated annotators' shared per-scene and per-view work."""
        return self.annotators(method.agent.perception_profile(run_profile(self.config, perception)), memo,
                               captioner)
