"""The caption of a view and the detections it is written from (what a VLM captioner would say).

``caption`` is the simulated annotator's captioner. ``LabelCaptioner`` is the offline stand-in of the
``captions`` role (a ``Captioner``, see ``perception.yolo``): it cannot see, so it names no room and
adds no attribute, and writes the caption from the detections' labels alone; the model-backed
captioner (``reasoning.openai.captioner``) falls back to it.
"""

from __future__ import annotations

from dataclasses import dataclass

from coneqsa.catalog import CATEGORIES
from coneqsa.types import Detection, Observation

__all__ = ["LabelCaptioner", "Seen", "caption"]

NUMBER_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten")


@dataclass(frozen=True, slots=True)
class Seen:
    """One detection before it becomes a ``Detection``: what the caption needs beside it."""

    detection: Detection
    pixels: int
    instance: int  # -1 for a false positive
    support: int  # instance index of the object it stands on, or -1


def _article(phrase: str) -> str:
    return ("an " if phrase[:1] in "aeiou" else "a ") + phrase


def caption(room: str, seen: list[Seen], max_objects: int) -> str:
    """'A view of the kitchen with a white refrigerator, two chairs and a red kettle on the counter.'"""
    listing = _listing(seen, max_objects)
    return f"A view of the {room} with {listing}." if listing else f"A view of the {room}."


def _listing(seen: list[Seen], max_objects: int) -> str | None:
    """'a white refrigerator, two chairs and a red kettle on the counter', or None for no object."""
    listed = sorted(seen, key=lambda s: -s.pixels)[:max_objects]
    label_of = {s.instance: s.detection.label for s in listed if s.instance >= 0}
    supports = {s.support for s in listed if s.support in label_of}
    groups: dict[tuple[str, str, str, str], int] = {}
    for s in listed:
        if s.instance in supports:
            continue  # named as the thing another object stands on
        a = s.detection.attributes
        key = (s.detection.label, a.get("color", ""), a.get("state", ""), label_of.get(s.support, ""))
        groups[key] = groups.get(key, 0) + 1
    phrases = []
    for (label, color, state, on), n in groups.items():
        noun = label if n == 1 else CATEGORIES[label].plural_name
        words = f"{color} {noun}" if color else noun
        count = NUMBER_WORDS[n] if n < len(NUMBER_WORDS) else str(n)
        words = _article(words) if n == 1 else f"{count} {words}"
        if state:
            words += f" ({state})"
        if on:
            words += f" on the {on}"
        phrases.append(words)
    if not phrases:
        return None
    return phrases[0] if len(phrases) == 1 else ", ".join(phrases[:-1]) + " and " + phrases[-1]


class LabelCaptioner:
    """A ``Captioner`` that sees no image: room unknown (""), attributes as detected, caption from labels."""

    def __init__(self, max_objects: int = 8) -> None:
        self.max_objects = max_objects

    def describe(self, obs: Observation,
                 detections: tuple[Detection, ...]) -> tuple[str, str, tuple[dict[str, str], ...]]:
        seen = [Seen(d, d.box.area, -1, -1) for d in detections if d.label in CATEGORIES]
        listing = _listing(seen, self.max_objects)
        others = sorted({d.label for d in detections if d.label not in CATEGORIES})
        if others:
            listing = ", ".join([*([listing] if listing else []), *others])
        text = f"A view with {listing}." if listing else "A view with nothing recognised."
        return "", text, tuple(dict(d.attributes) for d in detections)
