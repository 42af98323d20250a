"""The agent's datasheet of its own perception: recall by size and distance, false positives, attribute
accuracy and how much of each error persists per object.

A robot's detector comes with such a sheet; the reasoner uses it to turn "not seen" into evidence of
absence and to fuse repeated views as correlated evidence. The sheet has one source, the sensor's
published noise model: ``PerceptionModel.for_profile`` reads the simulated annotator's profile
(``coneqsa.perception.config.AnnotatorConfig``) that the method's agent settings name
(``AgentSettings.perception``), and the class holds no numbers of its own for the sensor (its fields
have no defaults but ``sees`` and ``hidden_share``), so the agent's model cannot drift from the sensor
it describes nor copy it silently. That profile is the error model of the sensor, as a datasheet
states one, never a scene, its objects, the world's room priors or its confusion lists (docs/design.md
§8b says why reading it is legitimate, and what it idealises). ``PerceptionModel.blind()`` is the sheet
of an annotator that sees nothing (the ``none`` profile of the floors): not seeing a thing then says
nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from coneqsa.perception.config import AnnotatorConfig
from coneqsa.types import CameraIntrinsics

__all__ = ["PerceptionModel"]

# Gauss-Hermite nodes for E[f(z)], z ~ N(0, 1): the per-object persistent miss logit.
_GH_X, _GH_W = np.polynomial.hermite_e.hermegauss(16)
_GH_W = _GH_W / _GH_W.sum()


def _sigmoid(x: float) -> float:
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


@dataclass(frozen=True, slots=True)
class PerceptionModel:
    """What the agent knows of its perception's errors (see the module docstring).

    ``miss_*``: the per-view miss chance ``miss_max * sigmoid(miss_bias + miss_per_m * d -
    miss_per_log_area * ln(a / min_pixels) + persistent_miss_sd * z)`` of an object of pixel area ``a``
    at ``d`` metres, ``z`` fixed per object. ``fp_per_view`` / ``phantoms_per_room``: spurious detections
    per view and persistent ones per room (seen in a view with chance ``phantom_view_rate``); their
    confidence logit centres on ``fp_confidence_logit``, a real one's on ``confidence_bias -
    confidence_per_m * d + confidence_per_log_area * ln(a / min_pixels)``, both with sd
    ``confidence_noise`` per view. ``attribute_error(d)``: per-view colour/state error; with chance
    ``persistent_attribute_error`` an object's attribute is misread alike in a share ``stickiness`` of
    its views. ``persistent_confusion``: share of objects read as a fixed similar label.
    ``hidden_share`` is not the sensor's but the homes': the share of objects that no view from where the
    agent walks shows (behind or under furniture); it is chosen on the validation split, not read from
    the annotator (0.15 on the 63-category houses; 0.3 on the 266-category ones, which hold 2.5x as many
    objects, chosen on 60 validation scenes among 0.15, 0.3, 0.45).
    """

    miss_max: float
    miss_bias: float
    miss_per_m: float
    miss_per_log_area: float
    persistent_miss_sd: float
    min_pixels: int
    max_range_m: float
    focal_px: float
    hfov_deg: float
    fp_per_view: float
    phantoms_per_room: float
    phantom_view_rate: float
    fp_confidence_logit: float
    confidence_bias: float
    confidence_per_m: float
    confidence_per_log_area: float
    confidence_noise: float
    attribute_error_max: float
    attribute_error_mid_m: float
    attribute_error_scale_m: float
    persistent_attribute_error: float
    stickiness: float
    persistent_confusion: float
    room_error_rate: float
    sees: bool = True
    hidden_share: float = 0.3

    @classmethod
    def from_annotator(cls, cfg: AnnotatorConfig, intrinsics: CameraIntrinsics | None = None) -> PerceptionModel:
        k = intrinsics or CameraIntrinsics()
        return cls(
            sees=True, miss_max=cfg.miss_max, miss_bias=cfg.miss_bias, miss_per_m=cfg.miss_per_m,
            miss_per_log_area=cfg.miss_per_log_area, persistent_miss_sd=cfg.persistent_miss_sd,
            min_pixels=cfg.min_pixels, max_range_m=min(cfg.max_range_m, k.max_depth_m), focal_px=k.focal_px,
            hfov_deg=k.hfov_deg, fp_per_view=cfg.false_positive_rate, phantoms_per_room=cfg.phantoms_per_room,
            phantom_view_rate=cfg.phantom_view_rate, fp_confidence_logit=cfg.false_positive_confidence_bias,
            confidence_bias=cfg.confidence_bias, confidence_per_m=cfg.confidence_per_m,
            confidence_per_log_area=cfg.confidence_per_log_area, confidence_noise=cfg.confidence_noise,
            attribute_error_max=cfg.attribute_error_max, attribute_error_mid_m=cfg.attribute_error_mid_m,
            attribute_error_scale_m=cfg.attribute_error_scale_m,
            persistent_attribute_error=max(cfg.persistent_colour_error, cfg.persistent_state_error),
            stickiness=cfg.persistent_stickiness, persistent_confusion=cfg.persistent_confusion,
            room_error_rate=cfg.room_error_rate)

    @classmethod
    def for_profile(cls, profile: str) -> PerceptionModel:
        """The sheet of the annotator profile ``profile`` ("none": ``blind()``)."""
        return cls.blind() if profile == "none" else cls.from_annotator(AnnotatorConfig.profile(profile))

    @classmethod
    def blind(cls) -> PerceptionModel:
        """The sheet of a sensor that sees nothing (only ``sees`` is read then)."""
        return replace(cls.for_profile("realistic"), sees=False)

    # --------------------------------------------------------------------------------- detection
    def pixel_area(self, size_m: float, distance_m: float) -> float:
        """Pixels an object of side ``size_m`` covers at ``distance_m`` (a square of that side)."""
        side = self.focal_px * size_m / max(distance_m, 0.3)
        return side * side

    def miss(self, distance_m: float, size_m: float, z: float = 0.0) -> float:
        """Chance one view with the object in its field misses it."""
        if not self.sees:
            return 1.0
        if distance_m > self.max_range_m:
            return 1.0
        a = self.pixel_area(size_m, distance_m)
        if a < self.min_pixels:
            return 1.0
        x = (self.miss_bias + self.miss_per_m * distance_m - self.miss_per_log_area * math.log(a / self.min_pixels)
             + self.persistent_miss_sd * z)
        return self.miss_max * _sigmoid(x)

    def all_missed(self, views: float, distance_m: float, size_m: float) -> float:
        """Chance ``views`` views of an object (at ``distance_m``) all miss it: the persistent miss logit
        is shared by the views, so this is E_z[miss(z) ** views], not miss ** views."""
        if not self.sees or views <= 0:
            return 1.0
        vals = [self.miss(distance_m, size_m, float(z)) ** views for z in _GH_X]
        return float(np.dot(_GH_W, vals))

    def views_in_field(self, views_in_room: int) -> float:
        """Expected views whose field holds a given spot of a room, of ``views_in_room`` taken there
        (the agent turns about, so a spot is in view about hfov / 360 of the time)."""
        return views_in_room * min(self.hfov_deg, 360.0) / 360.0

    # ------------------------------------------------------------------------------- confidences
    def real_logit(self, distance_m: float, size_m: float) -> float:
        """Mean confidence logit of a real object's detection at ``distance_m``."""
        a = max(self.pixel_area(size_m, distance_m), self.min_pixels)
        return (self.confidence_bias - self.confidence_per_m * distance_m
                + self.confidence_per_log_area * math.log(a / self.min_pixels))

    def spurious_tracks(self, views: int, label_share: float) -> float:
        """Expected spurious tracks of one label in a room after ``views`` views there: per-view false
        positives and persistent phantoms (labelled ``label_share`` of the time), and persistent
        confusions of a similar object."""
        if not self.sees:
            return 0.0
        per_view = self.fp_per_view * views * label_share
        phantoms = self.phantoms_per_room * (1.0 - (1.0 - self.phantom_view_rate) ** max(views, 0)) * label_share
        confused = self.persistent_confusion * self.stickiness * min(1.0, 4.0 * label_share)
        return per_view + phantoms + confused

    def attribute_error(self, distance_m: float) -> float:
        return self.attribute_error_max * _sigmoid((distance_m - self.attribute_error_mid_m)
                                                   / self.attribute_error_scale_m)

    def attribute_posterior(self, agree: float, views: float, alternatives: int, distance_m: float = 2.5,
                            prior: float | None = None) -> float:
        """P(the value ``agree`` of ``views`` views report is right), with the persistent error shared by
        the object's views: under it, the views repeat one wrong value (``stickiness``), so agreeing views
        are not independent evidence. ``alternatives``: how many other values the attribute has."""
        n = max(views, 1.0)
        k = min(max(agree, 0.0), n)
        e = min(max(self.attribute_error(distance_m), 1e-4), 0.5)
        m = max(alternatives, 1)
        rho, s = self.persistent_attribute_error, self.stickiness
        p0 = 1.0 / (m + 1) if prior is None else prior

        def binom(p: float) -> float:
            p = min(max(p, 1e-9), 1 - 1e-9)
            return math.exp(k * math.log(p) + (n - k) * math.log1p(-p))

        # truth = the value: views say it unless misread (per view) or read as a fixed wrong value.
        right = (1 - rho) * binom(1 - e) + rho * binom((1 - s) * (1 - e))
        # truth = another value: the views say this one per view (spread over the others), or all alike.
        # (The fixed wrong value is this one for 1 in ``m`` of the other truths.)
        wrong = ((1 - rho) * binom(e / m) + rho / m * binom(s + (1 - s) * e / m)
                 + rho * (1 - 1 / m) * binom((1 - s) * e / m))
        num = p0 * right
        den = num + (1 - p0) * wrong
        return num / den if den > 0 else p0
