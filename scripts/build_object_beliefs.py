"""Build the agent's beliefs of how big things are and what they stand on (``src/coneqsa/data/objects_minilm.json``).

The agent's reasoner and Group Memory need a thing's size (a small thing is only seen from nearby; a large
one's centroid wanders with the part in view) and its usual supports (a cup is found on a counter or a
table, so a counter seen is worth walking to). Those are world facts: the world's vocabulary
(``data/household.toml``) states them for the houses it builds, and the agent must not read them. This
script reads only the *names* of the world's things (``coneqsa.catalog.category_names``) and asks a
public sentence model (all-MiniLM-L6-v2, the ``minilm`` extra's bundled weights), calibrated on facts of
general knowledge written here, none taken from the vocabulary's sizes or placements.

Sizes. ``SIZE_ANCHORS``: about 160 things (most of them not categories of the vocabulary; 17 are one's
name or synonym) with a typical footprint (longest horizontal side) and height in metres. A thing's size
is the similarity-weighted geometric mean of its nearest anchors (cosine of the names' embeddings
averaged over ``NAME_TEMPLATES``, weights ``softmax(cos / tau)`` over the ``k`` nearest): things alike in
kind are alike in size (utensils, appliances, furniture). ``tau`` and ``k`` are chosen on ``TAUS`` x
``NEIGHBOUR_COUNTS`` by leave-one-out over the anchors; the header records that error, which is large
(MiniLM knows kinds better than sizes: about 0.95 in log metres against a spread of 1.16). Nothing else
is tuned.

Supports. ``SUPPORT_ANCHORS``: about 100 facts "a T is usually found standing on an S: yes / no" about
everyday things. P(T on S) is a logistic function of four features, each standardised by the anchors'
mean and sd: how related the two names are (cosine), how much S reads as a surface to put things on
(cosine with ``SURFACE_SENTENCE``), the believed size ratio log(size S / size T) (a thing stands on
something bigger than itself) and the thing's believed size (small things stand on things, large ones
on the floor), fitted with a small ridge penalty to the anchors (the header records its leave-one-out
accuracy). For each thing the file keeps the ``SUPPORTS_KEPT`` likeliest supports among the
vocabulary's other things with P at least ``SUPPORT_MIN``; the rest count as 0.

Re-run whenever the catalog's names or this script's anchors change (the header holds the digests of the
thing list and of this script's inputs, which a fast test checks; a rebuild from MiniLM is checked by a
test that runs with ``CONEQSA_REBUILD_CHECK=1`` and the ``minilm`` extra, or by ``--check``):

    PYTHONPATH=src /path/to/venv-with-minilm/bin/python scripts/build_object_beliefs.py [--check]
"""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from coneqsa.reasoning import built_data

Embed = Callable[[list[str]], np.ndarray]

#: Sentences naming a thing whose embeddings are averaged (one phrasing's quirks average out).
NAME_TEMPLATES: tuple[str, ...] = ("a {thing}", "a photo of a {thing}", "a {thing} at home")
#: The grids searched by leave-one-out over ``SIZE_ANCHORS``.
TAUS: tuple[float, ...] = (0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.2, 0.3)
NEIGHBOUR_COUNTS: tuple[int, ...] = (3, 5, 8, 12, 20, 30)
SURFACE_SENTENCE = "a flat surface to put things on, like a table, a shelf or a counter"
RIDGE = 0.01
SUPPORTS_KEPT = 6
SUPPORT_MIN = 0.2

#: (thing, footprint m, height m): a typical example's longest horizontal side and its height, as it
#: usually stands or lies. General knowledge, written for this script.
SIZE_ANCHORS: tuple[tuple[str, float, float], ...] = (
    ("paperclip", 0.03, 0.005), ("coin", 0.025, 0.002), ("thimble", 0.02, 0.02), ("earring", 0.02, 0.01),
    ("battery", 0.05, 0.015), ("matchbox", 0.05, 0.015), ("lipstick", 0.02, 0.08), ("lighter", 0.025, 0.08),
    ("salt shaker", 0.04, 0.09), ("pill bottle", 0.04, 0.08), ("rubber duck", 0.1, 0.09), ("mug", 0.12, 0.1),
    ("sponge", 0.1, 0.03), ("teaspoon", 0.14, 0.01), ("comb", 0.18, 0.01), ("hairbrush", 0.23, 0.05),
    ("pepper grinder", 0.06, 0.2), ("water bottle", 0.07, 0.25), ("paperback novel", 0.18, 0.03),
    ("cheese grater", 0.1, 0.23), ("spatula", 0.3, 0.02), ("whisk", 0.28, 0.06), ("ladle", 0.32, 0.05),
    ("lunch box", 0.25, 0.1), ("soccer ball", 0.22, 0.22), ("kettlebell", 0.2, 0.25), ("shoebox", 0.33, 0.12),
    ("hand cream", 0.04, 0.12), ("potted cactus", 0.12, 0.18), ("cereal bowl", 0.16, 0.07),
    ("coat hook", 0.05, 0.1), ("doorbell", 0.06, 0.1), ("wall outlet", 0.07, 0.12), ("shower head", 0.15, 0.1),
    ("bird feeder", 0.2, 0.3), ("waffle iron", 0.3, 0.12), ("lampshade", 0.4, 0.3), ("sewing box", 0.35, 0.2),
    ("bread bin", 0.4, 0.2), ("toaster oven", 0.45, 0.28), ("stand mixer", 0.35, 0.36),
    ("food processor", 0.25, 0.4), ("espresso machine", 0.35, 0.35), ("wastebasket", 0.3, 0.35),
    ("tennis racket", 0.68, 0.03), ("violin", 0.6, 0.1), ("skateboard", 0.8, 0.1), ("baseball bat", 0.85, 0.07),
    ("hamster cage", 0.6, 0.4), ("cat carrier", 0.5, 0.3), ("pendant lamp", 0.4, 0.4), ("ceiling vent", 0.3, 0.05),
    ("towel rail", 0.6, 0.05), ("guitar amplifier", 0.5, 0.45), ("dehumidifier", 0.35, 0.6),
    ("footstool", 0.4, 0.4), ("wicker hamper", 0.5, 0.6), ("dollhouse", 0.8, 0.7), ("bidet", 0.55, 0.4),
    ("bar cart", 0.8, 0.85), ("changing table", 0.9, 0.95), ("wine cooler", 0.5, 0.85),
    ("water cooler", 0.35, 1.1), ("dog crate", 0.9, 0.65), ("rocking horse", 1.0, 0.8),
    ("rocking chair", 0.7, 1.05), ("recliner", 0.9, 1.05), ("punching bag", 0.4, 1.2),
    ("loveseat", 1.5, 0.85), ("credenza", 1.8, 0.8), ("chest freezer", 1.2, 0.85), ("futon", 1.9, 0.8),
    ("upright freezer", 0.7, 1.8), ("hutch", 1.2, 2.0), ("grandfather clock", 0.5, 2.0),
    ("folding screen", 1.6, 1.7), ("christmas tree", 1.2, 2.0), ("vending machine", 1.0, 1.8),
    ("grand piano", 2.0, 1.0), ("billiard table", 2.6, 0.8), ("rowing machine", 2.2, 0.5),
    ("jacuzzi", 2.0, 0.9), ("motorcycle", 2.1, 1.1), ("car", 4.5, 1.5),
    ("saucepan", 0.35, 0.12), ("colander", 0.25, 0.12), ("rolling pin", 0.45, 0.06), ("measuring cup", 0.1, 0.1),
    ("corkscrew", 0.12, 0.03), ("can opener", 0.18, 0.03), ("egg cup", 0.05, 0.06), ("mixing bowl", 0.28, 0.13),
    ("wok", 0.5, 0.15), ("baking tray", 0.45, 0.03), ("loofah", 0.15, 0.08), ("shower caddy", 0.3, 0.6),
    ("hair straightener", 0.3, 0.04), ("nail polish", 0.03, 0.07), ("perfume bottle", 0.06, 0.12),
    ("makeup bag", 0.25, 0.12), ("headboard", 1.6, 1.2), ("sectional sofa", 2.8, 0.85), ("magazine rack", 0.4, 0.5),
    ("floor cushion", 0.6, 0.15), ("pouf", 0.5, 0.4), ("entertainment center", 1.8, 1.5),
    ("record player", 0.45, 0.15), ("vinyl record", 0.31, 0.005), ("dvd player", 0.43, 0.06),
    ("soundbar", 0.9, 0.07), ("candelabra", 0.3, 0.4), ("hole punch", 0.15, 0.08), ("tape dispenser", 0.15, 0.08),
    ("letter opener", 0.2, 0.01), ("webcam", 0.09, 0.05), ("usb stick", 0.05, 0.01),
    ("external hard drive", 0.12, 0.02), ("clothes peg", 0.07, 0.01), ("lint roller", 0.2, 0.05),
    ("doorstop", 0.1, 0.04), ("shoehorn", 0.4, 0.01), ("walking stick", 0.9, 0.03), ("tricycle", 0.7, 0.6),
    ("baby bottle", 0.06, 0.17), ("pacifier", 0.06, 0.03), ("diaper bag", 0.4, 0.3), ("bassinet", 0.9, 0.85),
    ("scratching post", 0.4, 0.8), ("watering can", 0.45, 0.3), ("flower pot", 0.2, 0.2), ("snow globe", 0.1, 0.12),
    ("trophy", 0.15, 0.35), ("photo album", 0.3, 0.05), ("chess set", 0.4, 0.08), ("deck of cards", 0.09, 0.02),
    ("dice", 0.016, 0.016), ("kite", 0.9, 0.02), ("wardrobe trunk", 1.0, 0.6), ("bunk", 2.0, 1.6),
    ("filing tray", 0.35, 0.08), ("writing desk", 1.2, 0.75), ("dressing table", 1.1, 0.75),
    ("laundry hamper", 0.5, 0.6), ("garden bench", 1.5, 0.85), ("kitchen scale", 0.2, 0.04),
    ("electric fan heater", 0.25, 0.3), ("tumble dryer", 0.6, 0.85), ("chest of drawers", 0.9, 1.1),
    ("garage door", 2.4, 2.1), ("patio door", 1.8, 2.1), ("bay window", 2.0, 1.5), ("porch", 3.0, 2.5),
    ("staircase", 3.0, 2.6), ("range cooker", 0.9, 0.9), ("double oven", 0.6, 0.9), ("hot tub", 2.0, 0.9),
    ("washbasin", 0.55, 0.2), ("shower tray", 0.9, 0.05), ("kitchen sink unit", 1.0, 0.9),
    ("freestanding bathtub", 1.7, 0.6), ("wood burner", 0.5, 0.7), ("boiler", 0.45, 0.7),
    ("wall shelf", 0.8, 0.04), ("mantelpiece", 1.4, 0.1), ("french window", 1.4, 2.0),
)

#: (thing, support, 1 if the thing is usually found standing on the support else 0): general knowledge.
SUPPORT_ANCHORS: tuple[tuple[str, str, int], ...] = (
    ("mug", "kitchen counter", 1), ("mug", "desk", 1), ("mug", "coffee table", 1), ("mug", "dining table", 1),
    ("mug", "toilet", 0), ("mug", "ceiling light", 0), ("mug", "painting", 0), ("mug", "pen", 0),
    ("mug", "curtain", 0),
    ("salt shaker", "dining table", 1), ("salt shaker", "kitchen counter", 1), ("salt shaker", "bathtub", 0),
    ("salt shaker", "bed", 0),
    ("paperback novel", "nightstand", 1), ("paperback novel", "shelf", 1), ("paperback novel", "coffee table", 1),
    ("paperback novel", "oven", 0), ("paperback novel", "sink", 0), ("paperback novel", "cup", 0),
    ("paperback novel", "window", 0),
    ("hairbrush", "vanity", 1), ("hairbrush", "dresser", 1), ("hairbrush", "stove", 0),
    ("hairbrush", "microwave", 0),
    ("lipstick", "vanity", 1), ("lipstick", "stove", 0), ("lipstick", "refrigerator", 0),
    ("espresso machine", "kitchen counter", 1), ("espresso machine", "bed", 0),
    ("espresso machine", "nightstand", 0), ("espresso machine", "plate", 0),
    ("stand mixer", "kitchen counter", 1), ("stand mixer", "sofa", 0), ("stand mixer", "bathtub", 0),
    ("toaster oven", "kitchen counter", 1), ("toaster oven", "bed", 0), ("toaster oven", "vanity", 0),
    ("water bottle", "desk", 1), ("water bottle", "nightstand", 1), ("water bottle", "stove", 0),
    ("lunch box", "kitchen counter", 1), ("lunch box", "toilet", 0),
    ("rubber duck", "bathtub", 1), ("rubber duck", "stove", 0),
    ("sponge", "sink", 1), ("sponge", "bed", 0), ("sponge", "bookshelf", 0),
    ("hand cream", "nightstand", 1), ("hand cream", "vanity", 1), ("hand cream", "stove", 0),
    ("pepper grinder", "dining table", 1), ("pepper grinder", "bed", 0),
    ("potted cactus", "shelf", 1), ("potted cactus", "desk", 1), ("potted cactus", "bathtub", 0),
    ("potted cactus", "stove", 0),
    ("cereal bowl", "dining table", 1), ("cereal bowl", "toilet", 0), ("cereal bowl", "bed", 0),
    ("sewing box", "shelf", 1), ("sewing box", "sink", 0),
    ("lampshade", "floor", 0), ("bird feeder", "bed", 0),
    ("shoebox", "wardrobe", 1), ("shoebox", "stove", 0),
    ("paperclip", "desk", 1), ("paperclip", "bathtub", 0),
    ("cheese grater", "kitchen counter", 1), ("cheese grater", "sofa", 0),
    ("waffle iron", "kitchen counter", 1), ("waffle iron", "nightstand", 0),
    ("matchbox", "mantelpiece", 1), ("matchbox", "bed", 0),
    ("mug", "coaster", 1), ("mug", "tray", 1), ("perfume bottle", "tray", 1), ("perfume bottle", "dresser", 1),
    ("espresso machine", "coaster", 0), ("record player", "shelf", 1), ("dvd player", "tv stand", 1),
    ("soundbar", "tv stand", 1), ("webcam", "monitor", 1), ("snow globe", "shelf", 1), ("trophy", "shelf", 1),
    ("loveseat", "shelf", 0), ("loveseat", "desk", 0), ("recliner", "kitchen counter", 0),
    ("recliner", "nightstand", 0), ("chest freezer", "desk", 0), ("grand piano", "coffee table", 0),
    ("futon", "shelf", 0), ("credenza", "kitchen counter", 0), ("wine cooler", "nightstand", 0),
    ("dog crate", "desk", 0), ("rocking chair", "dining table", 0), ("bar cart", "kitchen counter", 0),
    ("upright freezer", "shelf", 0), ("vending machine", "kitchen counter", 0), ("headboard", "dresser", 0),
    ("bassinet", "side table", 0), ("tricycle", "coffee table", 0),
)

OUT = Path(__file__).resolve().parents[1] / "src" / "coneqsa" / "data" / "objects_minilm.json"


def _digest(names: Sequence[str]) -> str:
    return hashlib.sha256("\n".join(names).encode()).hexdigest()[:16]


def inputs_digest() -> str:
    """Digest of everything written in this script that the build reads (anchors, templates, grids,
    constants): a test compares it with the shipped file's header, so an edit here without a rebuild fails."""
    parts = (NAME_TEMPLATES, TAUS, NEIGHBOUR_COUNTS, SURFACE_SENTENCE, RIDGE, SUPPORTS_KEPT, SUPPORT_MIN,
             SIZE_ANCHORS, SUPPORT_ANCHORS)
    return _digest([repr(p) for p in parts])


def name_vectors(embed: Embed, names: Sequence[str]) -> np.ndarray:
    """Unit vectors of each name: its sentences' embeddings (``NAME_TEMPLATES``) averaged."""
    acc = np.zeros((len(names), 0))
    for tpl in NAME_TEMPLATES:
        v = embed([tpl.format(thing=n) for n in names]).astype(np.float64)
        acc = v if acc.shape[1] == 0 else acc + v
    return acc / np.linalg.norm(acc, axis=1, keepdims=True)


def knn_log_sizes(sim: np.ndarray, log_sizes: np.ndarray, tau: float, k: int) -> np.ndarray:
    """(rows x 2) log sizes: the softmax(sim / tau)-weighted mean of the ``k`` nearest anchors' log sizes."""
    out = np.zeros((sim.shape[0], log_sizes.shape[1]))
    for i, row in enumerate(sim):
        near = np.argsort(-row, kind="stable")[:k]
        z = row[near] / tau
        w = np.exp(z - z.max())
        out[i] = (w / w.sum()) @ log_sizes[near]
    return out


def fit_sizes(embed: Embed) -> tuple[float, int, float]:
    """(tau, k, leave-one-out RMSE of log largest side) over ``SIZE_ANCHORS``, the best on the grids."""
    names = [a for a, _, _ in SIZE_ANCHORS]
    vec = name_vectors(embed, names)
    logs = np.log(np.array([[f, h] for _, f, h in SIZE_ANCHORS]))
    sim = vec @ vec.T
    np.fill_diagonal(sim, -np.inf)  # leave the anchor itself out
    best: tuple[float, int, float] | None = None
    for tau in TAUS:
        for k in NEIGHBOUR_COUNTS:
            pred = knn_log_sizes(sim, logs, tau, k)
            err = float(np.sqrt(np.mean((pred.max(axis=1) - logs.max(axis=1)) ** 2)))
            if best is None or err < best[2] - 1e-12:
                best = (tau, k, err)
    assert best is not None
    return best


def predict_sizes(embed: Embed, names: Sequence[str], tau: float, k: int) -> np.ndarray:
    """(names x 2) believed (footprint, height) in metres."""
    anchors = [a for a, _, _ in SIZE_ANCHORS]
    logs = np.log(np.array([[f, h] for _, f, h in SIZE_ANCHORS]))
    sim = name_vectors(embed, list(names)) @ name_vectors(embed, anchors).T
    for i, n in enumerate(names):  # an anchor's own fact stands for itself
        if n in anchors:
            sim[i, :] = -np.inf
            sim[i, anchors.index(n)] = 1.0
    return np.exp(knn_log_sizes(sim, logs, tau, k))


def sigmoid(x: np.ndarray) -> np.ndarray:
    return 1.0 / (1.0 + np.exp(-x))


def support_features(embed: Embed, things: Sequence[str], supports: Sequence[str],
                     largest: Callable[[Sequence[str]], np.ndarray]) -> np.ndarray:
    """(pairs x 4) raw features of each (thing, support) pair: relatedness cos(thing, support),
    surfaceness cos(support, ``SURFACE_SENTENCE``), the believed size ratio log(largest side of the
    support / of the thing) and the thing's log largest side (``largest``: believed largest sides)."""
    names = sorted(set(things) | set(supports))
    vec = dict(zip(names, name_vectors(embed, names), strict=True))
    size = dict(zip(names, np.log(largest(names)), strict=True))
    surface = embed([SURFACE_SENTENCE]).astype(np.float64)[0]
    surface /= np.linalg.norm(surface)
    return np.array([(float(vec[t] @ vec[s]), float(vec[s] @ surface), size[s] - size[t], size[t])
                     for t, s in zip(things, supports, strict=True)])


def design(raw: np.ndarray, centre: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The logistic model's inputs: 1 and each feature standardised by the anchors' mean and sd."""
    return np.hstack([np.ones((len(raw), 1)), (raw - centre) / scale])


def fit_logistic(x: np.ndarray, y: np.ndarray, ridge: float) -> tuple[np.ndarray, float]:
    """Weights minimising cross-entropy + ridge (not on the intercept), by Newton steps; and the loss."""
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
    return w, float(-np.mean(y * np.log(p) + (1 - y) * np.log(1 - p)))


def fit_supports(embed: Embed, largest: Callable[[Sequence[str]], np.ndarray]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    """(weights, feature centre, feature scale, anchor loss, leave-one-out accuracy) of the support model,
    fitted to ``SUPPORT_ANCHORS`` only."""
    raw = support_features(embed, [t for t, _, _ in SUPPORT_ANCHORS], [s for _, s, _ in SUPPORT_ANCHORS], largest)
    centre, scale = raw.mean(axis=0), raw.std(axis=0)
    x = design(raw, centre, scale)
    y = np.array([float(v) for _, _, v in SUPPORT_ANCHORS])
    w, loss = fit_logistic(x, y, RIDGE)
    right = 0
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        wi, _ = fit_logistic(x[keep], y[keep], RIDGE)
        right += int((sigmoid(x[i] @ wi) >= 0.5) == bool(y[i]))
    return w, centre, scale, loss, right / len(y)


def cached(embed: Embed) -> Embed:
    """``embed`` remembering each text's vector: the support model embeds every name many times."""
    seen: dict[str, np.ndarray] = {}

    def run(texts: list[str]) -> np.ndarray:
        new = [t for t in dict.fromkeys(texts) if t not in seen]
        if new:
            seen.update(zip(new, np.asarray(embed(new), dtype=np.float64), strict=True))
        return np.array([seen[t] for t in texts])

    return run


def build(embed: Embed, model: str) -> dict:
    """The file's content (plain JSON data) for the current catalog's thing names."""
    from coneqsa.catalog import category_names

    embed = cached(embed)
    things = sorted(category_names())
    tau, k, loo = fit_sizes(embed)
    sizes = predict_sizes(embed, things, tau, k)
    known: dict[str, float] = dict(zip(things, sizes.max(axis=1).tolist(), strict=True))

    def largest(names: Sequence[str]) -> np.ndarray:
        new = [n for n in dict.fromkeys(names) if n not in known]
        if new:
            known.update(zip(new, predict_sizes(embed, new, tau, k).max(axis=1).tolist(), strict=True))
        return np.array([known[n] for n in names])

    w, centre, scale, loss, loo_acc = fit_supports(embed, largest)
    table: dict[str, dict[str, float]] = {}
    for t in things:
        others = [s for s in things if s != t]
        p = sigmoid(design(support_features(embed, [t] * len(others), others, largest), centre, scale) @ w)
        order = sorted(range(len(others)), key=lambda j: (-p[j], others[j]))[:SUPPORTS_KEPT]
        row = {others[j]: round(float(p[j]), 3) for j in order if p[j] >= SUPPORT_MIN}
        if row:
            table[t] = dict(sorted(row.items()))
    header = {
        "model": model,
        "name_templates": list(NAME_TEMPLATES),
        "sizes": {"form": "exp(softmax(cos/tau)-weighted mean of the k nearest anchors' log sizes)", "tau": tau,
                  "k": k, "anchors": len(SIZE_ANCHORS), "loo_rmse_log_largest": round(loo, 6),
                  "units": "[footprint (longest horizontal side), height] in metres"},
        "supports": {"form": "sigmoid(w0 + w1*z(cos(thing, support)) + w2*z(cos(support, surface sentence)) "
                             "+ w3*z(log(size support / size thing)) + w4*z(log size thing))",
                     "surface_sentence": SURFACE_SENTENCE, "weights": [round(float(v), 6) for v in w],
                     "centre": [round(float(v), 6) for v in centre], "scale": [round(float(v), 6) for v in scale],
                     "anchors": len(SUPPORT_ANCHORS), "anchor_loss": round(loss, 6),
                     "loo_accuracy": round(loo_acc, 6), "ridge": RIDGE, "kept": SUPPORTS_KEPT,
                     "min": SUPPORT_MIN},
        "things": len(things),
        "things_digest": _digest(things),
        "inputs_digest": inputs_digest(),
        "built_by": "scripts/build_object_beliefs.py",
    }
    size_rows = {t: [round(float(f), 3), round(float(h), 3)] for t, (f, h) in zip(things, sizes, strict=True)}
    return {"header": header, "sizes": size_rows, "supports": table}


def main(argv: list[str] | None = None) -> int:
    return built_data.main(build, OUT, __doc__.split("\n\n")[0], argv)


if __name__ == "__main__":
    sys.exit(main())
