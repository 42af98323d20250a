"""The concept index: a phrase of the user's to the nearest catalog categories by meaning.

The Parser asks it when a question's subject names no catalog phrase ("duvet", "settee", "cushions"):
close enough, the subject is read as that category; otherwise the Parser says the thing cannot be
perceived and names the nearest. Two implementations of the ``ConceptIndex`` seam:

- ``ConceptTable``, the default: a shipped table (``data/concepts.json``, built offline by
  ``scripts/build_concepts.py`` with MiniLM) of about three thousand household words and every catalog
  name and synonym, each with its top three categories and cosine similarities. Lookup is exact after
  the Parser's normalisation (lower-case word tokens), then the singular, then the alternatives of an
  "X or Y" phrase (the worst-matched one: both must be perceivable), then the head noun (the last
  words) of a longer phrase. A word outside the table maps
  to nothing: the default install carries no model.
- ``MiniLMConcepts``: the same scoring for any text, with the ``minilm`` extra installed.

A category is scored by its best-matching label (its name or one of its synonyms); a category whose
labels share words with the phrase only as modifiers ("coat" and the coat rack, "couch cushion" and the
sofa) is left out (``heads_agree``): the embedding scores such pairs high on the shared word. The table's header
records the model, the digests of the word list and of the category labels it was built from, and the
similarity ``threshold`` the build chose on the word list (``choose_threshold``); a category that is no
longer in the catalog is dropped on load, and a stale table is reported by ``stale()``.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Final, Protocol

import numpy as np

from coneqsa.errors import Problem, ValidationError
from coneqsa.reasoning.lexicon import lexicon
from coneqsa.text import singular, word_tokens

__all__ = [
    "TABLE_FILE",
    "ConceptIndex",
    "ConceptTable",
    "MiniLMConcepts",
    "Nearest",
    "category_labels",
    "choose_threshold",
    "heads_agree",
    "labels_digest",
    "normalise",
]

#: The shipped table, inside the package's data folder.
TABLE_FILE: Final = "concepts.json"
#: Entries per phrase.
TOP_K: Final = 3
#: The threshold used when a table carries none (the value the shipped build chose; see the header).
DEFAULT_THRESHOLD: Final = 0.6

#: What a wrong mapping costs against a missed one when the threshold is chosen (``choose_threshold``).
_WRONG_COST: Final = 3

#: (category, cosine similarity), best first.
Nearest = tuple[tuple[str, float], ...]


class ConceptIndex(Protocol):
    """A phrase to its nearest catalog categories by meaning, best first; ``()`` when it knows nothing."""

    threshold: float

    def nearest(self, phrase: str) -> Nearest:
        ...


def normalise(phrase: str) -> str:
    """The Parser's normalisation: lower-case word tokens joined by single spaces."""
    return " ".join(word_tokens(phrase))


def category_labels(categories: Iterable[str] | None = None) -> dict[str, tuple[str, ...]]:
    """Each catalog category's labels for scoring: its name, then its synonyms (normalised, deduplicated)."""
    out: dict[str, tuple[str, ...]] = {}
    words = lexicon()
    for name in categories if categories is not None else words:
        cat = words[name]
        labels = dict.fromkeys(normalise(x) for x in (cat.name, *cat.synonyms))
        out[name] = tuple(x for x in labels if x)
    return out


def labels_digest(labels: Mapping[str, Sequence[str]]) -> str:
    """sha256 of the category labels, so a table built for another catalog is recognised as stale."""
    text = "\n".join(f"{k}\t{'|'.join(v)}" for k, v in sorted(labels.items()))
    return hashlib.sha256(text.encode()).hexdigest()


def _forms(phrase: str) -> list[str]:
    """The phrase, then with its last word singular ("cushions" -> "cushion")."""
    out = [phrase]
    *head, last = phrase.split(" ")
    stems = [singular(last), last[:-1] if last.endswith("s") else last]
    if last.endswith("ves"):
        stems += [last[:-3] + "f", last[:-3] + "fe"]  # shelves, knives
    for s in stems:
        form = " ".join([*head, s])
        if form not in out:
            out.append(form)
    return out


def _alternatives(phrase: str) -> list[str]:
    """The parts of "X or Y" / "X and Y" ("plates or bowls" -> plates, bowls); [] for a single phrase."""
    words = phrase.split(" ")
    parts, cur = [], []
    for w in words:
        if w in ("or", "and"):
            if cur:
                parts.append(" ".join(cur))
            cur = []
        else:
            cur.append(w)
    if cur:
        parts.append(" ".join(cur))
    return parts if len(parts) > 1 else []


def _weakest(candidates: Iterable[Nearest]) -> Nearest:
    """The part of an either-or phrase that matches worst: each part must be perceivable for the whole."""
    found = list(candidates)
    if not found or not all(found):
        return ()
    return min(found, key=lambda c: c[0][1])


@dataclass(frozen=True, slots=True)
class ConceptTable:
    """The shipped table (see the module docstring); ``entries`` maps a normalised phrase to its nearest."""

    entries: Mapping[str, Nearest]
    threshold: float = DEFAULT_THRESHOLD
    header: Mapping[str, Any] | None = None

    @classmethod
    def shipped(cls) -> ConceptTable:
        """The table in the package's data folder."""
        ref = resources.files("coneqsa") / "data" / TABLE_FILE
        return cls.from_json(ref.read_text(encoding="utf-8"), f"coneqsa/data/{TABLE_FILE}")

    @classmethod
    def from_file(cls, path: str | Path) -> ConceptTable:
        return cls.from_json(Path(path).read_text(encoding="utf-8"), str(path))

    @classmethod
    def from_json(cls, text: str, where: str) -> ConceptTable:
        """Parse a table; categories the catalog no longer holds are dropped from each entry."""
        try:
            data = json.loads(text)
            header, raw = data["header"], data["entries"]
            threshold = float(header.get("threshold", DEFAULT_THRESHOLD))
            known = lexicon()
            entries: dict[str, Nearest] = {}
            for phrase, near in raw.items():
                kept = tuple((str(c), float(s)) for c, s in near if c in known)
                entries[str(phrase)] = kept
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ValidationError("bad concept table", [Problem(where, "entries", f"unreadable: {exc}")]) from None
        if not 0.0 < threshold <= 1.0:
            problem = Problem(where, "header.threshold", f"{threshold!r} is not in (0, 1]")
            raise ValidationError("bad concept table", [problem])
        return cls(entries, threshold, header)

    def stale(self) -> bool:
        """Whether the catalog's categories or synonyms changed since the table was built (re-run
        ``scripts/build_concepts.py``)."""
        built = (self.header or {}).get("categories_sha256")
        return built != labels_digest(category_labels())

    def lookup(self, phrase: str) -> Nearest:
        """Exact entry of a normalised phrase or of its singular form; ``()`` when absent."""
        for form in _forms(phrase):
            found = self.entries.get(form)
            if found is not None:
                return found
        return ()

    def nearest(self, phrase: str) -> Nearest:
        p = normalise(phrase)
        if not p:
            return ()
        found = self.lookup(p)
        if found:
            return found
        alts = _alternatives(p)
        if alts:
            return _weakest(self.nearest(a) for a in alts)
        words = p.split(" ")
        for k in range(len(words) - 1, 0, -1):  # "woven basket" -> "basket"; "big red plastic box" -> ...
            found = self.lookup(" ".join(words[-k:]))
            if found:
                return found
        return ()


class MiniLMConcepts:
    """``ConceptIndex`` for any text with the ``minilm`` extra: each phrase embedded, scored against every
    category's labels (cosine, best label per category). The shipped table is built with it."""

    def __init__(self, embedder: Any | None = None, *, threshold: float = DEFAULT_THRESHOLD,
                 categories: Iterable[str] | None = None) -> None:
        if embedder is None:
            from coneqsa.memory.embedders.minilm import MiniLMEmbedder

            embedder = MiniLMEmbedder()
        self._embedder = embedder
        self.threshold = threshold
        self.labels = category_labels(categories)
        flat = [(c, label) for c, labels in self.labels.items() for label in labels]
        self._owner = np.array([i for i, c in enumerate(self.labels) for _ in self.labels[c]])
        self._names = tuple(self.labels)
        self._label_text = tuple(label for _, label in flat)
        self._vectors = np.asarray(embedder.embed(list(self._label_text)), dtype=np.float32)

    def nearest(self, phrase: str) -> Nearest:
        p = normalise(phrase)
        return self.nearest_many([p])[0] if p else ()

    def nearest_many(self, phrases: Sequence[str], *, exclude_label: bool = False) -> list[Nearest]:
        """``nearest`` of each phrase (already normalised); with ``exclude_label`` a phrase that is itself a
        category label is scored without that label (the build's leave-one-out check)."""
        if not phrases:
            return []
        vecs = np.asarray(self._embedder.embed(list(phrases)), dtype=np.float32)
        sims = vecs @ self._vectors.T
        out: list[Nearest] = []
        for row, phrase in zip(sims, phrases, strict=True):
            left_out = np.array([exclude_label and t == phrase for t in self._label_text])
            row = np.where(left_out, -2.0, row).astype(np.float64)
            per = np.full(len(self._names), -2.0, dtype=np.float64)
            np.maximum.at(per, self._owner, row)
            kept = [j for j, name in enumerate(self._names) if not self._modifier_only(phrase, name)]
            order = sorted(kept, key=lambda j: (-round(float(per[j]), 3), self._names[j]))[:TOP_K]
            out.append(tuple((self._names[j], round(float(per[j]), 3)) for j in order if per[j] > -2.0))
        return out

    def _modifier_only(self, phrase: str, category: str) -> bool:
        """Whether the phrase shares words with the category's labels only off their heads ("couch cushion"
        and the sofa, whose label "couch" it names as a modifier; "tv remote" keeps "remote" for the remote
        control but leaves the tv out)."""
        sharing = [label for label in self.labels[category] if _shares(phrase, label)]
        return bool(sharing) and not any(heads_agree(phrase, label) for label in sharing)


def _shares(phrase: str, label: str) -> bool:
    return bool({singular(w) for w in phrase.split(" ")} & {singular(w) for w in label.split(" ")})


def heads_agree(phrase: str, label: str) -> bool:
    """False when the two share a word but not their head noun (the last word, singular): "coat" is not a
    "coat rack", nor "toilet paper" a "toilet"; the embedding scores such pairs high on the shared word."""
    pw, lw = [singular(w) for w in phrase.split(" ")], [singular(w) for w in label.split(" ")]
    return not set(pw) & set(lw) or pw[-1] == lw[-1]


def choose_threshold(positives: Sequence[tuple[Nearest, str]], negatives: Sequence[Nearest]) -> tuple[float, dict]:
    """The similarity threshold that reads the most of a labelled set right, and its figures.

    A positive (its nearest, the right category) is right when its top category is the right one and
    clears the threshold; a negative (a household word naming no catalog thing) is right when its top
    similarity stays below. A wrong mapping counts three times a missed one (``_WRONG_COST``), and ties
    go to the higher threshold: a wrong mapping sends the agent after the wrong thing with confidence
    (the cushions on a bed counted as sofas), a miss only leaves the question to a low-confidence answer
    from priors.
    """
    cands = sorted({round(n[0][1], 3) for n, _ in positives if n} | {round(n[0][1], 3) for n in negatives if n})
    best: tuple[int, float] = (-1, 1.0)
    for t in cands:
        score = _score(positives, negatives, t)
        if score[0] + _WRONG_COST * score[1] >= best[0]:
            best = (score[0] + _WRONG_COST * score[1], t)
    t = best[1] if best[0] >= 0 else DEFAULT_THRESHOLD
    pos_ok, neg_ok = _score(positives, negatives, t)
    return t, {"positives": len(positives), "positives_right": pos_ok, "negatives": len(negatives),
               "negatives_right": neg_ok}


def _score(positives: Sequence[tuple[Nearest, str]], negatives: Sequence[Nearest], t: float) -> tuple[int, int]:
    pos = sum(1 for n, cat in positives if n and n[0][0] == cat and n[0][1] >= t)
    neg = sum(1 for n in negatives if not n or n[0][1] < t)
    return pos, neg
