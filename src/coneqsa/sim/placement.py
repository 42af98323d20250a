"""What each room of a generated house holds: a per-house perturbation of the vocabulary's room priors.

The vocabulary's ``rooms`` table is the world's prior, never a particular house. Each house draws its own
table around it (``house_priors``: Beta around each probability, fixtures kept), fills every room from
that table (``room_inventory``), then moves a share of its portable objects to other rooms
(``displace``), so that an agent guessing from commonsense alone is often wrong about a given house.
The reasoner's own commonsense (``coneqsa.reasoning.commonsense``) is written separately.

Every draw about a category comes from its own stream, a hash of (house key, category name, what is
drawn), never from a generator shared by the categories: a category added to the vocabulary changes no
other category's draws, so a house it does not enter stays byte for byte what it was.
"""

from __future__ import annotations

import hashlib
import struct
from collections.abc import Sequence

import numpy as np
from scipy.special import betaincinv

from coneqsa.catalog import Category, Vocabulary, builtin_vocabulary
from coneqsa.sim.scenegen_config import SceneGenConfig
from coneqsa.sim.spec import RoomSpec

__all__ = ["HousePriors", "category_uniforms", "displace", "house_inventories", "house_priors", "is_portable",
           "room_inventory"]

#: category -> room type -> chance that a room of that type in this house holds at least one.
HousePriors = dict[str, dict[str, float]]

#: Objects with a footprint up to this (m2) can be carried to another room.
_PORTABLE_AREA_M2 = 0.5
_SCALE = 1.0 / 2**53


def category_uniforms(key: int, *parts: str, n: int = 1) -> tuple[float, ...]:
    """``n`` uniform draws in [0, 1) that depend on the house ``key`` and ``parts`` (a category name, what
    is drawn) only: BLAKE2b of them, 53 bits a draw."""
    msg = "\x1f".join((str(key), *parts)).encode()
    out, block = [], 0
    while len(out) < n:
        digest = hashlib.blake2b(msg + b"\x1e%d" % block, digest_size=64).digest()
        out.extend((v >> 11) * _SCALE for v in struct.unpack("<8Q", digest))
        block += 1
    return tuple(out[:n])


def is_portable(cat: Category) -> bool:
    """Small loose things a person leaves anywhere: not furniture others stand on, not a fixture (a
    category every room of some type has), not on a wall or ceiling, and at most ``0.5 m2`` of floor;
    never a hazard, a surface or a fixture."""
    fixture = max(cat.rooms.values(), default=0.0) >= 1.0
    return (cat.kind in ("object", "light") and cat.placement in ("floor", "surface") and not cat.surface
            and not fixture and cat.size[0] * cat.size[1] <= _PORTABLE_AREA_M2)


def house_priors(key: int, cfg: SceneGenConfig, vocabulary: Vocabulary | None = None) -> HousePriors:
    """This house's room priors: each probability ``p`` in (0, 1) of the vocabulary's houses redrawn from
    ``Beta(k p, k (1 - p))`` with ``k = cfg.prior_concentration`` (mean ``p``), by the inverse CDF at a
    draw of the category's own stream; 0 and 1 are kept."""
    vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
    k = cfg.prior_concentration
    out: HousePriors = {}
    for cat in vocab.world_categories():
        row = {}
        for room_type, p in cat.rooms.items():
            if p <= 0.0 or p >= 1.0:
                row[room_type] = p
            else:
                (u,) = category_uniforms(key, cat.name, "prior", room_type)
                row[room_type] = float(betaincinv(k * p, k * (1.0 - p), u))
        out[cat.name] = row
    return out


def room_inventory(key: int, cfg: SceneGenConfig, room: RoomSpec, priors: HousePriors,
                   vocabulary: Vocabulary | None = None) -> list[Category]:
    """Object instances of one room drawn from the house's priors, in vocabulary order, each category
    from its own stream; a child's bedroom gets at least one child's item and a dining table always
    comes with chairs."""
    vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
    out: list[Category] = []
    child_items: list[Category] = []
    for cat in vocab.world_categories():
        if cat.extra.get("room_name") == room.name:
            p = cfg.p_child_item
            child_items.append(cat)
        else:
            p = priors.get(cat.name, {}).get(room.type, 0.0)
        if p <= 0:
            continue
        has, many = category_uniforms(key, cat.name, "in", room.id, n=2)
        if has < p:
            out.extend([cat] * (cat.count[0] + int(many * (cat.count[1] - cat.count[0] + 1))))
    if child_items and not any(c in child_items for c in out):
        (u,) = category_uniforms(key, "child's item", room.id)
        out.append(child_items[int(u * len(child_items))])
    names = {c.name for c in out}
    if "dining table" in names and "chair" not in names:
        chair = vocab.categories["chair"]
        (u,) = category_uniforms(key, "chair", "with table", room.id)
        out.extend([chair] * (chair.count[0] + int(u * (chair.count[1] - chair.count[0] + 1))))
    return out


def displace(rng: np.random.Generator, cfg: SceneGenConfig, rooms: Sequence[RoomSpec],
             inventories: list[list[Category]], vocabulary: Vocabulary | None = None) -> list[list[Category]]:
    """Move each portable instance, with chance ``cfg.p_displaced``, to another room picked uniformly
    among those it can stand in (for a surface object: a room whose inventory has one of its supports).
    Returns new lists; each keeps catalog order so placement does not depend on where a thing came from."""
    has = [{c.name for c in inv} for inv in inventories]
    vocab = vocabulary if vocabulary is not None else builtin_vocabulary()
    order = {name: i for i, name in enumerate(vocab.categories)}
    out: list[list[Category]] = [[] for _ in rooms]
    for i, inv in enumerate(inventories):
        for cat in inv:
            dest = i
            if is_portable(cat) and rng.random() < cfg.p_displaced:
                ok = [j for j in range(len(rooms)) if j != i
                      and (cat.placement != "surface" or any(s in has[j] for s in cat.on))]
                if ok:
                    dest = ok[int(rng.integers(len(ok)))]
            out[dest].append(cat)
    return [sorted(inv, key=lambda c: order[c.name]) for inv in out]


def house_inventories(rng: np.random.Generator, key: int, cfg: SceneGenConfig, rooms: Sequence[RoomSpec],
                      vocabulary: Vocabulary | None = None) -> list[list[Category]]:
    """Every room's inventory, in the order of ``rooms``: drawn from this house's priors (the streams of
    house ``key``), then displaced (``rng``: what is moved depends only on what the rooms hold)."""
    priors = house_priors(key, cfg, vocabulary)
    drawn = [room_inventory(key, cfg, room, priors, vocabulary) for room in rooms]
    return displace(rng, cfg, rooms, drawn, vocabulary)
