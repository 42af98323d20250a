"""Build the agent's commonsense (``src/coneqsa/data/commonsense_minilm.json``) from MiniLM sentence embeddings.

The agent's belief of where household things are must come from a source the world was not written
from. This script reads only the *names* of the world's things (``coneqsa.catalog.CATEGORIES``) and room
types, never their room priors or look-alikes, and asks a public sentence model (all-MiniLM-L6-v2, the
``minilm`` extra's bundled weights) how close each thing is to each room.

Similarity. ``s(t, r)`` is the cosine between a sentence naming the thing and one naming the room,
averaged over ``TEMPLATES`` (a thing alone, a photo of it, things found in a room, a home's room): one
phrasing's quirks average out.

Calibration into P(at least one ``t`` in a room of type ``r``). Two things matter: *where* a thing is,
among rooms (a relative judgement: the kettle is nearer the kitchen than any other room), and *whether*
it is anywhere in particular (an absolute one: a window is near every room, a guitar near none). So

    p(t, r) = sigmoid(a + b * log(R * softmax_r(s(t, .) / tau)) + c * s(t, r))

with ``R`` the number of room types (a uniform thing scores log 1 = 0), the softmax over the room types
only (a named room such as "child's bedroom" is scored against the same normaliser). The four constants
(``tau`` on a grid, ``a``, ``b``, ``c`` by a ridge-penalised logistic fit with soft targets) are fitted to
``ANCHORS``: 43 obvious facts of general knowledge about 20 things (a pillow, a frying pan, shampoo),
written here and none taken from the vocabulary's priors (``data/household.toml``); they were chosen
against the first 63-category catalog, outside it, and 19 of the 20 things are categories of the
266-category vocabulary now. Nothing else is tuned.

Named rooms (``NAMED_ROOMS``) are kept for a thing only where the name raises its chance by at least
``NAMED_MARGIN`` over the room's type (a crib in the child's bedroom): a bare type already stands for
any room of that type.

Look-alikes. ``confusions``: for each thing, up to ``NEIGHBOURS`` other things whose name embeddings
("a photo of a {t}") have cosine at least ``CONFUSION_MIN``: the labels Group Memory may merge and the
explorer looks closer at. The world's detector confusions (``Category.similar``) are never read.

Re-run whenever the catalog's names change (the thing list's digest is in the header; a test checks the
shipped file covers every category name):

    PYTHONPATH=src /path/to/venv-with-minilm/bin/python scripts/build_commonsense.py [--check]
"""

from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np

from coneqsa.reasoning import built_data

#: (thing sentence, room sentence) pairs whose cosines are averaged.
TEMPLATES: tuple[tuple[str, str], ...] = (
    ("a {thing}", "a {room}"),
    ("a photo of a {thing}", "a photo of a {room}"),
    ("a {thing}", "things found in a {room}"),
    ("a {thing} at home", "a home's {room}"),
)
#: Rooms known by name as well as by type: their type is the room type their name contains.
NAMED_ROOMS: tuple[str, ...] = ("child's bedroom", "master bedroom", "guest bedroom", "guest bathroom")
NAMED_MARGIN = 0.05
#: The grid of softmax temperatures tried.
TAUS: tuple[float, ...] = (0.01, 0.015, 0.02, 0.03, 0.05, 0.08)
RIDGE = 0.01
#: The similarity feature is (s - SIM_CENTRE) / SIM_SCALE: cosines of these templates lie in about 0.2-0.8,
#: so the ridge penalty weighs it like the relative feature.
SIM_CENTRE = 0.5
SIM_SCALE = 0.1
NEIGHBOURS = 3
CONFUSION_MIN = 0.55
CONFUSION_TEMPLATE = "a photo of a {thing}"

#: (thing, room type, chance that a room of that type in an ordinary home holds at least one): general
#: knowledge, written for this script; most things are deliberately not catalog categories.
ANCHORS: tuple[tuple[str, str, float], ...] = (
    ("toilet", "bathroom", 0.97), ("toilet", "kitchen", 0.01), ("toilet", "bedroom", 0.01),
    ("bed", "bedroom", 0.97), ("bed", "kitchen", 0.01),
    ("stove", "kitchen", 0.95), ("stove", "bedroom", 0.01),
    ("sofa", "living room", 0.9), ("sofa", "bathroom", 0.01),
    ("washing machine", "laundry room", 0.95), ("washing machine", "office", 0.01),
    ("pillow", "bedroom", 0.95), ("pillow", "kitchen", 0.02), ("pillow", "living room", 0.5),
    ("frying pan", "kitchen", 0.9), ("frying pan", "bathroom", 0.01), ("frying pan", "bedroom", 0.01),
    ("shampoo", "bathroom", 0.9), ("shampoo", "office", 0.01),
    ("toothbrush", "bathroom", 0.9), ("toothbrush", "dining room", 0.01),
    ("stapler", "office", 0.6), ("stapler", "bathroom", 0.01),
    ("doormat", "hallway", 0.6), ("doormat", "bathroom", 0.05),
    ("dining table", "dining room", 0.95), ("dining table", "bathroom", 0.01),
    ("houseplant", "living room", 0.5), ("houseplant", "bathroom", 0.1),
    ("light switch", "hallway", 0.9), ("light switch", "bedroom", 0.9),
    ("cereal box", "kitchen", 0.6), ("cereal box", "laundry room", 0.01),
    ("piano", "living room", 0.1), ("piano", "kitchen", 0.01),
    ("bicycle", "hallway", 0.1), ("bicycle", "bedroom", 0.02),
    ("globe", "office", 0.1), ("globe", "bathroom", 0.01),
    ("scarf", "hallway", 0.2), ("scarf", "kitchen", 0.01),
    ("painting", "living room", 0.5), ("painting", "bathroom", 0.05),
)

OUT = Path(__file__).resolve().parents[1] / "src" / "coneqsa" / "data" / "commonsense_minilm.json"


def _digest(names: list[str]) -> str:
    return hashlib.sha256("\n".join(names).encode()).hexdigest()[:16]


def similarities(embed, things: list[str], rooms: list[str]) -> np.ndarray:
    """(things x rooms) cosine of thing and room sentences, averaged over ``TEMPLATES``."""
    out = np.zeros((len(things), len(rooms)))
    for t_tpl, r_tpl in TEMPLATES:
        et = embed([t_tpl.format(thing=t) for t in things]).astype(np.float64)
        er = embed([r_tpl.format(room=r) for r in rooms]).astype(np.float64)
        out += et @ er.T
    return out / len(TEMPLATES)


def features(sim: np.ndarray, n_types: int, tau: float) -> np.ndarray:
    """(things x rooms x 3): 1, log(R * softmax over the first ``n_types`` columns), the similarity."""
    z = sim / tau
    top = z[:, :n_types].max(axis=1, keepdims=True)
    lse = top + np.log(np.exp(z[:, :n_types] - top).sum(axis=1, keepdims=True))
    rel = z - lse + np.log(n_types)
    return np.stack([np.ones_like(sim), rel, (sim - SIM_CENTRE) / SIM_SCALE], axis=-1)


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def fit_logistic(x: np.ndarray, y: np.ndarray, ridge: float) -> tuple[np.ndarray, float]:
    """Weights minimising soft-target cross-entropy + ridge (not on the intercept), by Newton steps."""
    w = np.zeros(x.shape[1])
    pen = np.full(x.shape[1], ridge)
    pen[0] = 0.0
    for _ in range(100):
        p = sigmoid(x @ w)
        grad = x.T @ (p - y) / len(y) + pen * w
        hess = (x.T * (p * (1 - p))) @ x / len(y) + np.diag(pen + 1e-9)
        step = np.linalg.solve(hess, grad)
        w -= step
        if np.abs(step).max() < 1e-12:
            break
    p = np.clip(sigmoid(x @ w), 1e-9, 1 - 1e-9)
    loss = float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p)))
    return w, loss


def calibrate(embed, room_types: list[str]) -> tuple[float, np.ndarray, float]:
    """(tau, weights, anchor loss) fitted to ``ANCHORS`` only."""
    a_things = sorted({t for t, _, _ in ANCHORS})
    sim = similarities(embed, a_things, room_types)
    best = None
    for tau in TAUS:
        f = features(sim, len(room_types), tau)
        x = np.array([f[a_things.index(t), room_types.index(r)] for t, r, _ in ANCHORS])
        y = np.array([p for _, _, p in ANCHORS])
        w, loss = fit_logistic(x, y, RIDGE)
        if best is None or loss < best[2] - 1e-12:
            best = (tau, w, loss)
    assert best is not None
    return best


def confusions(embed, things: list[str]) -> dict[str, list[str]]:
    """Each thing's nearest other things by name embedding, at least ``CONFUSION_MIN``, at most ``NEIGHBOURS``."""
    e = embed([CONFUSION_TEMPLATE.format(thing=t) for t in things]).astype(np.float64)
    sim = e @ e.T
    out: dict[str, list[str]] = {}
    for i, t in enumerate(things):
        order = sorted((j for j in range(len(things)) if j != i), key=lambda j: (-sim[i, j], things[j]))
        near = [things[j] for j in order[:NEIGHBOURS] if sim[i, j] >= CONFUSION_MIN]
        if near:
            out[t] = near
    return out


def build(embed, model: str) -> dict:
    """The file's content (plain JSON data) for the current catalog's thing names."""
    from coneqsa.catalog import CATEGORIES, ROOM_TYPES

    things = sorted(CATEGORIES)
    room_types = list(ROOM_TYPES)
    rooms = room_types + [r for r in NAMED_ROOMS if r not in room_types]
    tau, w, loss = calibrate(embed, room_types)
    sim = similarities(embed, things, rooms)
    prob = sigmoid(features(sim, len(room_types), tau) @ w)
    type_of = {r: next(t for t in sorted(room_types, key=len, reverse=True) if t in r) for r in rooms}
    table: dict[str, dict[str, float]] = {}
    for i, t in enumerate(things):
        row = {}
        for j, r in enumerate(rooms):
            p = round(float(prob[i, j]), 3)
            if r not in room_types and p < row[type_of[r]] + NAMED_MARGIN:
                continue
            row[r] = max(p, 0.001)
        table[t] = dict(sorted(row.items()))
    header = {
        "model": model,
        "templates": [list(t) for t in TEMPLATES],
        "room_types": room_types,
        "named_rooms": list(NAMED_ROOMS),
        "named_margin": NAMED_MARGIN,
        "calibration": {"form": "sigmoid(a + b*log(R*softmax(s/tau)) + c*s)", "tau": tau,
                        "a": round(float(w[0]), 6), "b": round(float(w[1]), 6), "c": round(float(w[2]), 6),
                        "anchors": len(ANCHORS), "anchor_loss": round(loss, 6), "ridge": RIDGE},
        "confusion": {"template": CONFUSION_TEMPLATE, "min_cosine": CONFUSION_MIN, "neighbours": NEIGHBOURS},
        "things": len(things),
        "things_digest": _digest(things),
        "built_by": "scripts/build_commonsense.py",
    }
    return {"header": header, "rooms": table, "confusions": confusions(embed, things)}


def main(argv: list[str] | None = None) -> int:
    return built_data.main(build, OUT, __doc__.split("\n\n")[0], argv)


if __name__ == "__main__":
    sys.exit(main())
