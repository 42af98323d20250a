"""The simulated annotator: the offline stand-in for YOLOv11 detections plus a Qwen2.5-VL captioner.

It reads the instance and depth images of an observation (which only a simulated annotator may
interpret) and writes the semantic record the paper stores: the room label of the view, a caption,
and detections with label, confidence, attributes, box and a 3D position back-projected from depth
and pose. Every kind of error a real detector and captioner make is modelled, seeded, and set by
``AnnotatorConfig`` (``coneqsa.perception.config``): the default ``realistic`` profile makes some
errors persist per object across views (``coneqsa.perception.persistent``), ``clean`` draws every
error fresh per view, and ``perfect`` turns them all off for the ``oracle`` method.

Camera convention (shared with the built-in ray caster): the camera sits at ``intrinsics.height_m``
above the agent's position, looks level along ``pose.yaw``; pixel ``(row, col)`` has its centre at
``(col + 0.5, row + 0.5)``, columns grow to the right, rows downwards, and ``depth`` is planar depth
along the optical axis.
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from coneqsa.catalog import CATEGORIES, COLORS, ROOM_TYPES, STATE_PAIRS, opposite_state
from coneqsa.errors import Problem, ValidationError
from coneqsa.memo import BoundedMemo
from coneqsa.perception.base import Annotator
from coneqsa.perception.caption import Seen, caption
from coneqsa.perception.config import PROFILES, AnnotatorConfig
from coneqsa.perception.kernels import view_pixels
from coneqsa.perception.persistent import ObjectTraits, Phantom, object_traits, room_phantoms
from coneqsa.sim.spec import SceneSpec
from coneqsa.types import Box, CameraIntrinsics, Detection, Observation, Pose, SemanticRecord

__all__ = [
    "PROFILES",
    "AnnotatorConfig",
    "NullAnnotator",
    "PerceptionMemo",
    "SimulatedAnnotator",
    "annotator_factory",
    "backproject",
    "miss_probability",
]

#: Persistent-error sets kept per scene: (profile, seed) pairs of the scenario's methods.
_EPISODES_KEPT = 16
#: False positives are never placed on pixels nearer than this (a camera pressed against a surface).
_MIN_FP_DEPTH_M = 0.1
#: A phantom hidden behind a surface more than this in front of it is not seen.
_PHANTOM_OCCLUSION_M = 0.25


def _sigmoid(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-x))


def miss_probability(cfg: AnnotatorConfig, distance_m: np.ndarray, pixels: np.ndarray,
                     offset: np.ndarray | float = 0.0) -> np.ndarray:
    """``p_miss`` of instances at planar distance ``distance_m`` covering ``pixels`` pixels (no range cut);
    ``offset`` is each object's persistent miss logit (0 for a typical object)."""
    area = np.log(np.maximum(np.asarray(pixels, dtype=float), 1.0) / cfg.min_pixels)
    return cfg.miss_max * _sigmoid(cfg.miss_bias + cfg.miss_per_m * np.asarray(distance_m) -
                                   cfg.miss_per_log_area * area + offset)


def _rays(intr: CameraIntrinsics) -> tuple[np.ndarray, np.ndarray]:
    """Per-column rightward and per-row upward offsets of a pixel's ray at unit planar depth."""
    f = intr.focal_px
    u = (np.arange(intr.width) + 0.5 - intr.width / 2.0) / f
    v = (intr.height / 2.0 - (np.arange(intr.height) + 0.5)) / f
    return u, v


def backproject(rows: np.ndarray, cols: np.ndarray, depth: np.ndarray, pose: Pose,
                intrinsics: CameraIntrinsics) -> np.ndarray:
    """World points (N x 3: x, y, z) seen at pixels ``(rows, cols)`` with planar depths ``depth``."""
    u, v = _rays(intrinsics)
    d = np.asarray(depth, dtype=float)
    return _to_world(pose, intrinsics.height_m, d, d * u[np.asarray(cols)], d * v[np.asarray(rows)])


def _to_world(pose: Pose, camera_height: float, forward: np.ndarray, right: np.ndarray,
              up: np.ndarray) -> np.ndarray:
    """Camera-frame offsets (forward, right, up in metres) to world points (N x 3)."""
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return np.stack([pose.x + forward * c + right * s, pose.y + forward * s - right * c,
                     camera_height + up], axis=1)


class SimulatedAnnotator:
    """Noisy, seeded semantic records from observations of one scene (see ``AnnotatorConfig``).

    Deterministic given the seed and the sequence of observations since construction or ``reset``.
    It reads ground truth (the scene spec, instance images); only the simulator side may use it.
    """

    def __init__(self, scene: SceneSpec, config: AnnotatorConfig | None = None, *,
                 seed: int | None = None, memo: PerceptionMemo | None = None) -> None:
        """``memo``: the scene's tables and per-view objects shared with other annotators (same results)."""
        self.scene = scene
        self.config = config if config is not None else AnnotatorConfig()
        work = memo.scene(scene) if memo is not None else None
        self._tables = work.tables if work is not None else _SceneTables(scene)
        self._views = work.views if work is not None else None
        self._episodes = work.episodes if work is not None else None
        self._rays: dict[CameraIntrinsics, tuple[np.ndarray, np.ndarray]] = {}
        self._seed: int | None = None
        self._rng = np.random.default_rng(0)
        self._sticky_rng = np.random.default_rng(0)
        self._traits: tuple[ObjectTraits, ...] = ()
        self._miss_offset = np.zeros(len(scene.objects))
        self._phantoms: tuple[Phantom, ...] = ()
        self.reset(seed=seed)

    def reset(self, *, seed: int | None = None, stream: int = 0) -> None:
        """Restart the random stream: from ``seed``, or from the last seed given (fresh entropy if none).
        ``stream`` > 0: another robot's annotator in the same episode: its per-view draws are its own, the
        objects' persistent errors and the rooms' phantoms are the episode's (the world's, not a sensor's)."""
        if seed is not None:
            self._seed = seed
        elif self._seed is None:
            self._seed = int(np.random.SeedSequence().entropy)  # type: ignore[arg-type]
        if stream < 0:
            raise ValidationError("invalid annotator stream", [Problem("SimulatedAnnotator.reset", "stream",
                                                                       f"must be >= 0, got {stream}")])
        self._rng = np.random.default_rng(self._seed if stream == 0 else [self._seed & 0xFFFFFFFF, 0x7EA3, stream])
        # Persistent errors come from their own generators, so the per-view stream above is the same
        # whatever they are (the clean profile gives what it always gave).
        cfg, tab = self.config, self._tables
        self._sticky_rng = np.random.default_rng([self._seed & 0xFFFFFFFF, 0x5717C4] if stream == 0 else
                                                 [self._seed & 0xFFFFFFFF, 0x5717C4, stream])
        if cfg.persistent:
            memo, key = self._episodes, (cfg, self._seed)
            kept = memo.get(key) if memo is not None else None
            if kept is None:
                traits = tuple(object_traits(cfg, o, self._seed) for o in self.scene.objects)
                offset = np.array([t.miss_logit for t in traits], dtype=float)
                offset.flags.writeable = False
                phantoms = tuple(ph for i, r in enumerate(self.scene.rooms)
                                 for ph in room_phantoms(cfg, r, *tab.fp_labels[i], seed=self._seed))
                kept = (traits, offset, phantoms)
                if memo is not None:
                    memo.put(key, kept)
            self._traits, self._miss_offset, self._phantoms = kept

    @property
    def traits(self) -> tuple[ObjectTraits, ...]:
        """Each object's persistent traits this episode (empty when the profile has none)."""
        return self._traits

    @property
    def phantoms(self) -> tuple[Phantom, ...]:
        """This episode's persistent hallucinations."""
        return self._phantoms

    def annotate(self, obs: Observation) -> SemanticRecord:
        cfg, tab = self.config, self._tables
        inst, depth = np.asarray(obs.instance), np.asarray(obs.depth)
        intr = obs.intrinsics
        if inst.ndim != 2 or inst.shape != depth.shape or inst.shape != (intr.height, intr.width):
            raise ValidationError("observation does not match its intrinsics", [Problem(
                f"observation step {obs.step}", "instance/depth",
                f"shapes {inst.shape} and {depth.shape} must both be ({intr.height}, {intr.width})")])
        rays = self._rays.get(intr)
        if rays is None:
            rays = self._rays[intr] = _rays(intr)
        room_index = tab.room_index_at(obs.pose.x, obs.pose.y)
        room = self._room_label(room_index)
        seen = self._detect_instances(obs, inst, depth, rays)
        seen += self._false_positives(obs, inst, depth, rays, room_index)
        if self._phantoms:
            seen += self._phantom_detections(obs, depth)
        text = caption(room, seen, cfg.caption_max_objects)
        return SemanticRecord(step=obs.step, pose=obs.pose, room=room, caption=text,
                              detections=tuple(s.detection for s in seen))

    # -- pieces of one annotation ---------------------------------------------------------------

    def _room_label(self, room_index: int) -> str:
        tab = self._tables
        u, pick = self._rng.random(2)
        if u < self.config.room_error_rate:
            others = tab.other_room_types[room_index]
            return others[min(int(pick * len(others)), len(others) - 1)]
        if self.config.room_labels == "type":
            return tab.room_types[room_index]
        return tab.room_names[room_index]

    def _view_objects(self, obs: Observation, inst: np.ndarray, depth: np.ndarray,
                      rays: tuple[np.ndarray, np.ndarray]) -> _ViewObjects:
        """``_objects_in_view`` of this view, from the memo when the view's arrays are the very read-only
        arrays seen before (held weakly: a freed array's id given to a new one is no hit)."""
        memo, min_px = self._views, self.config.min_pixels
        if memo is None or inst.flags.writeable or depth.flags.writeable:
            return _objects_in_view(inst, depth, obs.pose, obs.intrinsics, rays, len(self._tables.category), min_px)
        key = (id(inst), id(depth), obs.pose, obs.intrinsics, min_px)
        hit = memo.get(key)
        if hit is not None and hit[0]() is inst and hit[1]() is depth:
            return hit[2]
        view = _objects_in_view(inst, depth, obs.pose, obs.intrinsics, rays, len(self._tables.category), min_px)
        memo.put(key, (weakref.ref(inst), weakref.ref(depth), view))
        return view

    def _detect_instances(self, obs: Observation, inst: np.ndarray, depth: np.ndarray,
                          rays: tuple[np.ndarray, np.ndarray]) -> list[Seen]:
        cfg, tab, rng = self.config, self._tables, self._rng
        view = self._view_objects(obs, inst, depth, rays)
        if view.top >= len(tab.category):
            raise ValidationError("observation does not match the scene", [Problem(
                f"observation step {obs.step}", "instance",
                f"instance index {view.top} but scene {self.scene.id!r} has {len(tab.category)} objects")])
        visible, npx, dist, boxes = view.visible, view.pixels, view.distance, view.box
        k = visible.size
        if k == 0:
            return []
        pos = view.position

        # One block of draws per view, whatever the config, so the stream depends on the views only.
        draws = rng.random((7, k))
        gauss = rng.standard_normal((4, k))
        persistent = bool(self._traits)
        p_miss = miss_probability(cfg, dist, npx, self._miss_offset[visible] if persistent else 0.0)
        detected = (draws[0] >= p_miss) & (dist <= cfg.max_range_m)
        p_conf = np.minimum(cfg.confusion_max, cfg.confusion_base + cfg.confusion_per_m * dist)
        confused = (draws[1] < p_conf) & tab.has_similar[visible]
        sticky = (self._sticky_rng.random((3, k)) < cfg.persistent_stickiness) if persistent else None
        p_attr = cfg.attribute_error_max * _sigmoid((dist - cfg.attribute_error_mid_m) /
                                                    cfg.attribute_error_scale_m)
        colour_wrong, state_wrong = draws[3] < p_attr, draws[4] < p_attr
        area = np.log(npx / cfg.min_pixels)
        logit = (cfg.confidence_bias - cfg.confidence_per_m * dist + cfg.confidence_per_log_area * area
                 - cfg.confusion_confidence_penalty * confused + cfg.confidence_noise * gauss[3])
        confidence = np.clip(_sigmoid(logit), 1e-3, 1.0)
        sigma = cfg.position_sigma_base_m + cfg.position_sigma_per_m * dist
        pos = pos + gauss[:3].T * sigma[:, None]

        out = []
        for j in np.flatnonzero(detected):
            i = int(visible[j])
            spec = self.scene.objects[i]
            label, color, state = spec.category, spec.color, spec.state
            c_wrong, s_wrong = bool(colour_wrong[j]), bool(state_wrong[j])
            trait = self._traits[i] if sticky is not None else None
            if trait is not None and trait.label is not None and sticky[0, j]:
                label = trait.label  # the same mistake as in other views, and as confident
            elif confused[j]:
                sim = tab.similar[i]
                label = sim[min(int(draws[2, j] * len(sim)), len(sim) - 1)]
            if trait is not None and trait.color is not None and sticky[1, j]:
                color, c_wrong = trait.color, False
            if trait is not None and trait.state is not None and sticky[2, j]:
                state, s_wrong = trait.state, False
            attrs = self._attributes(spec.category, label, color, state, c_wrong, s_wrong, draws[5:, j])
            box = Box(int(boxes[j, 0]), int(boxes[j, 1]), int(boxes[j, 2]), int(boxes[j, 3]))
            det = Detection(label=label, confidence=float(confidence[j]),
                            position=(float(pos[j, 0]), float(pos[j, 1]), float(pos[j, 2])),
                            box=box, attributes=attrs, distance_m=float(dist[j]))
            out.append(Seen(det, int(npx[j]), i, int(tab.support[i])))
        return out

    def _attributes(self, true_cat: str, label: str, color: str | None, state: str | None,
                    colour_wrong: bool, state_wrong: bool, picks: np.ndarray) -> dict[str, str]:
        """What the captioner says about the crop, in the catalog's words and valid for ``label``."""
        attrs: dict[str, str] = {}
        if color is not None:
            if colour_wrong:
                pool = self._tables.other_colors[(true_cat, color)]
                color = pool[min(int(picks[0] * len(pool)), len(pool) - 1)]
            attrs["color"] = color
        known = CATEGORIES.get(label)  # a category a user's vocabulary added: its own state pair
        states = known.states if known is not None else next((p for p in STATE_PAIRS if state in p), ())
        if state is not None and states:
            if state_wrong:
                state = opposite_state(state)
            if state not in states:  # a confused label whose states are another pair
                state = states[min(int(picks[1] * len(states)), len(states) - 1)]
            attrs["state"] = state
        return attrs

    def _false_positives(self, obs: Observation, inst: np.ndarray, depth: np.ndarray,
                         rays: tuple[np.ndarray, np.ndarray], room_index: int) -> list[Seen]:
        cfg, rng, tab = self.config, self._rng, self._tables
        n = int(rng.poisson(cfg.false_positive_rate)) if cfg.false_positive_rate > 0 else 0
        if n == 0:
            return []
        labels, cum = tab.fp_labels[room_index]
        in_range = min(cfg.max_range_m, obs.intrinsics.max_depth_m)
        flat_depth = depth.ravel()
        ok = (inst.ravel() < 0) & (flat_depth < in_range) & (flat_depth > _MIN_FP_DEPTH_M)
        candidates = np.flatnonzero(ok)
        if candidates.size == 0 or not labels:
            return []
        intr, (u, v) = obs.intrinsics, rays
        n_labels = len(labels)
        out = []
        for _ in range(n):
            pick_px, pick_label, pick_col, pick_state = rng.random(4)
            noise, conf_noise = rng.standard_normal(3), rng.standard_normal()
            p = int(candidates[min(int(pick_px * candidates.size), candidates.size - 1)])
            r, c = divmod(p, intr.width)
            dist = float(depth[r, c])
            label = labels[min(int(np.searchsorted(cum, pick_label * cum[-1], side="right")), n_labels - 1)]
            cat = CATEGORIES[label]
            half_w = max(1, round(max(cat.size[0], cat.size[1]) / dist * intr.focal_px / 2))
            half_h = max(1, round(cat.size[2] / dist * intr.focal_px / 2))
            box = Box(max(0, r - half_h), max(0, c - half_w), min(intr.height, r + half_h),
                      min(intr.width, c + half_w))
            pos = _to_world(obs.pose, intr.height_m, np.array([dist]), np.array([dist * u[c]]),
                            np.array([dist * v[r]]))[0]
            pos = pos + noise * (cfg.position_sigma_base_m + cfg.position_sigma_per_m * dist)
            attrs: dict[str, str] = {}
            if cat.colors:
                attrs["color"] = cat.colors[min(int(pick_col * len(cat.colors)), len(cat.colors) - 1)]
            if cat.states:
                attrs["state"] = cat.states[min(int(pick_state * len(cat.states)), len(cat.states) - 1)]
            logit = cfg.false_positive_confidence_bias + cfg.confidence_noise * conf_noise
            conf = float(np.clip(_sigmoid(np.float64(logit)), 1e-3, 1.0))
            det = Detection(label=label, confidence=conf, position=(float(pos[0]), float(pos[1]),
                            float(pos[2])), box=box, attributes=attrs, distance_m=dist)
            out.append(Seen(det, box.area, -1, -1))
        return out



    def _phantom_detections(self, obs: Observation, depth: np.ndarray) -> list[Seen]:
        """Phantoms whose place this view sees (in the frame, in range, not hidden behind a surface),
        each reported with chance ``phantom_view_rate``."""
        cfg, rng, intr = self.config, self._sticky_rng, obs.intrinsics
        pts = np.array([ph.position for ph in self._phantoms], dtype=float)
        c, s = math.cos(obs.pose.yaw), math.sin(obs.pose.yaw)
        dx, dy = pts[:, 0] - obs.pose.x, pts[:, 1] - obs.pose.y
        forward, right, up = dx * c + dy * s, dx * s - dy * c, pts[:, 2] - intr.height_m
        reach = min(cfg.max_range_m, intr.max_depth_m)
        draws = rng.random((2, len(pts)))
        gauss = rng.standard_normal((4, len(pts)))
        out = []
        for j in np.flatnonzero((forward > 0.3) & (forward <= reach) & (draws[0] < cfg.phantom_view_rate)):
            col = math.floor(intr.width / 2 + right[j] / forward[j] * intr.focal_px)
            row = math.floor(intr.height / 2 - up[j] / forward[j] * intr.focal_px)
            if not (0 <= row < intr.height and 0 <= col < intr.width):
                continue
            if depth[row, col] < forward[j] - _PHANTOM_OCCLUSION_M:
                continue
            ph = self._phantoms[j]
            cat = CATEGORIES[ph.label]
            dist = float(forward[j])
            half_w = max(1, round(max(cat.size[0], cat.size[1]) / dist * intr.focal_px / 2))
            half_h = max(1, round(cat.size[2] / dist * intr.focal_px / 2))
            box = Box(max(0, row - half_h), max(0, col - half_w), min(intr.height, row + half_h),
                      min(intr.width, col + half_w))
            sigma = cfg.position_sigma_base_m + cfg.position_sigma_per_m * dist
            pos = np.asarray(ph.position) + gauss[:3, j] * sigma
            logit = cfg.false_positive_confidence_bias + 0.5 + cfg.confidence_noise * gauss[3, j]
            conf = float(np.clip(_sigmoid(np.float64(logit)), 1e-3, 1.0))
            det = Detection(label=ph.label, confidence=conf, position=(float(pos[0]), float(pos[1]), float(pos[2])),
                            box=box, attributes=dict(ph.attributes), distance_m=dist)
            out.append(Seen(det, box.area, -1, -1))
        return out


@dataclass(frozen=True, slots=True)
class _ViewObjects:
    """The objects one view shows with at least ``min_pixels`` pixels, a pure function of the view:
    scene indices, pixel counts, median planar distances, mean back-projected positions (k x 3) and
    boxes (k x 4: row0, col0, row1, col1). ``top``: the largest instance index seen (-1: none).
    Arrays are read-only."""

    top: int
    visible: np.ndarray
    pixels: np.ndarray
    distance: np.ndarray
    position: np.ndarray
    box: np.ndarray


def _objects_in_view(inst: np.ndarray, depth: np.ndarray, pose: Pose, intr: CameraIntrinsics,
                     rays: tuple[np.ndarray, np.ndarray], n_obj: int, min_pixels: int) -> _ViewObjects:
    """``_ViewObjects`` of one view (nothing visible when ``top`` is -1 or names no object of the scene)."""
    u, v = rays
    top, visible, npx, groups, slot, d, d_right, d_up, dist, box = view_pixels(
        np.ascontiguousarray(inst).ravel(), np.ascontiguousarray(depth).ravel(), n_obj, inst.shape[1],
        min_pixels, u, v)
    if visible.size == 0:
        none = np.zeros(0, dtype=np.int64)
        return _frozen(_ViewObjects(int(top), none, none, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4), np.int64)))
    # The sums stay numpy's reductions (their order of additions is numpy's).
    sum_d = np.add.reduceat(d, groups)[slot]
    sum_r = np.add.reduceat(d_right, groups)[slot]
    sum_u = np.add.reduceat(d_up, groups)[slot]
    pos = _to_world(pose, intr.height_m, sum_d / npx, sum_r / npx, sum_u / npx)
    return _frozen(_ViewObjects(int(top), visible, npx, dist, pos, box))


def _frozen(view: _ViewObjects) -> _ViewObjects:
    for a in (view.visible, view.pixels, view.distance, view.position, view.box):
        a.flags.writeable = False
    return view


@dataclass(frozen=True, slots=True)
class _SceneWork:
    spec: SceneSpec
    tables: _SceneTables
    views: BoundedMemo[tuple]
    episodes: BoundedMemo[tuple]  # (config, seed) -> the episode's persistent traits, miss logits, phantoms


class PerceptionMemo:
    """What the simulated annotator computes from a scene or a view alone, kept across its episodes
    (each method of a scenario builds its own annotator but sees many of the same views): the scene's
    tables, per view the objects it shows, and per (config, seed) the persistent errors of an episode
    (pure functions of the scene and seed). At most ``scenes`` scenes, ``views`` views each."""

    def __init__(self, *, scenes: int = 4, views: int = 1024) -> None:
        self._scenes: BoundedMemo[_SceneWork] = BoundedMemo(scenes)
        self._views_kept = views

    def scene(self, scene: SceneSpec) -> _SceneWork:
        """The scene's entry; a different scene under a known id gets a fresh one."""
        work = self._scenes.get(scene.id)
        if work is None or (work.spec is not scene and work.spec != scene):
            work = self._scenes.put(scene.id, _SceneWork(scene, _SceneTables(scene), BoundedMemo(self._views_kept),
                                                         BoundedMemo(_EPISODES_KEPT)))
        return work


class _SceneTables:
    """Per-scene lookups computed once: categories, supports, rooms and false-positive label priors."""

    def __init__(self, scene: SceneSpec) -> None:
        objects = scene.objects
        index = {o.id: i for i, o in enumerate(objects)}
        self.category = [o.category for o in objects]
        self.similar = [tuple(s for s in CATEGORIES[o.category].similar if s in CATEGORIES)
                        if o.category in CATEGORIES else () for o in objects]
        self.has_similar = np.array([bool(s) for s in self.similar], dtype=bool)
        self.support = np.array([index.get(o.on, -1) if o.on else -1 for o in objects], dtype=np.int64)
        self.other_colors: dict[tuple[str, str], tuple[str, ...]] = {}
        for o in objects:
            if o.color is not None:  # a user's category (not built in) may be misread as any colour
                known = CATEGORIES.get(o.category)
                own = tuple(c for c in known.colors if c != o.color) if known is not None else ()
                self.other_colors[(o.category, o.color)] = own or tuple(c for c in COLORS if c != o.color)
        rooms = scene.rooms
        self.room_names = [r.name for r in rooms]
        self.room_types = [r.type for r in rooms]
        self.other_room_types = [tuple(t for t in ROOM_TYPES if t != r.type) for r in rooms]
        self.rects = np.array([r.rect for r in rooms], dtype=float)
        self.fp_labels = [_fp_prior(r.type, r.name) for r in rooms]

    def room_index_at(self, x: float, y: float) -> int:
        """The room the agent stands in (first listed on a shared edge); the nearest one if none."""
        x0, y0, x1, y1 = self.rects.T
        inside = np.flatnonzero((x0 <= x) & (x <= x1) & (y0 <= y) & (y <= y1))
        if inside.size:
            return int(inside[0])
        dx = np.maximum(np.maximum(x0 - x, 0.0), x - x1)
        dy = np.maximum(np.maximum(y0 - y, 0.0), y - y1)
        return int(np.argmin(dx * dx + dy * dy))


def _fp_prior(room_type: str, room_name: str) -> tuple[tuple[str, ...], np.ndarray]:
    """Labels a detector might hallucinate in a room, with cumulative weights from the room priors."""
    labels, weights = [], []
    for name, cat in CATEGORIES.items():
        if cat.kind == "surface":  # a floor or a wall is never imagined: every room has one in view
            continue
        w = cat.rooms.get(room_type, 0.0)
        if cat.extra.get("room_name") == room_name:
            w = max(w, 0.5)
        if w > 0:
            labels.append(name)
            weights.append(w)
    return tuple(labels), np.cumsum(np.array(weights, dtype=float))


class NullAnnotator:
    """Sees nothing: room "unknown", no caption, no detections (proves that answers need perception)."""

    def reset(self, *, seed: int | None = None, stream: int = 0) -> None:
        return None

    def annotate(self, obs: Observation) -> SemanticRecord:
        return SemanticRecord(step=obs.step, pose=obs.pose, room="unknown", caption="", detections=())


def annotator_factory(profile: str, memo: PerceptionMemo | None = None) -> Callable[[SceneSpec, int], Annotator]:
    """Builds a scene's annotator for the named profile (see ``PROFILES``), or "none": one that sees nothing;
    ``memo``: shared by every annotator it builds."""
    if profile == "none":
        return lambda _scene, _seed: NullAnnotator()
    cfg = AnnotatorConfig.profile(profile)
    return lambda scene, seed: SimulatedAnnotator(scene, cfg, seed=seed, memo=memo)
