"""Requests as a model reads them: the evidence snapshot rendered as text, plus the same content as a
JSON data block, plus the retrieved views' images as image parts when the blob store holds their RGB.

The text is for the model; the JSON block carries exactly the fields the reasoner port defines
(questions, snapshots, frontiers), so a test server, or a model that prefers structure, can rebuild the
request without loss. ``data_block`` finds that block again. An image reference is
``<sha256>:<H>x<W>x<C>`` (a uint8 RGB blob); its content hash enters the cache key.
"""

from __future__ import annotations

import base64
import io
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS
from coneqsa.protocol.blobs import BlobStore
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.port import AssessRequest

__all__ = ["Rendered", "assess_request", "assess_snapshots", "data_block", "image_ref", "pack_evidence",
           "render_memory", "render_question", "render_retrieved", "rendered", "unpack_evidence"]

_BLOCK = re.compile(r"```json\n(.*?)\n```", re.S)


@dataclass(frozen=True, slots=True)
class Rendered:
    """One request's user message: its text, its image parts and their content hashes (for the cache key)."""

    text: str
    images: tuple[dict, ...] = ()
    image_hashes: tuple[str, ...] = ()

    def content(self) -> list[dict] | str:
        if not self.images:
            return self.text
        return [{"type": "text", "text": self.text}, *self.images]


def image_ref(sha256: str, shape: Sequence[int]) -> str:
    return f"{sha256}:{'x'.join(str(int(s)) for s in shape)}"


def _png(blobs: BlobStore, ref: str) -> tuple[str, bytes] | None:
    sha, _, dims = ref.partition(":")
    try:
        shape = tuple(int(x) for x in dims.split("x"))
        data = blobs.get(sha)
    except (KeyError, ValueError):
        return None
    if len(shape) != 3 or shape[2] != 3 or len(data) != int(np.prod(shape)):
        return None
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.frombuffer(data, dtype=np.uint8).reshape(shape)).save(buf, format="PNG")
    return sha, buf.getvalue()


def render_question(q: QuestionView) -> str:
    opts = []
    for i, c in enumerate(q.choices):
        mark = " (not an option)" if c.strip() == DUMMY_CHOICE else ""
        opts.append(f"{LETTERS[i]}) {c}{mark}")
    reading = ", ".join(f"{k}={v}" for k, v in (("kind", q.kind), ("object", q.object), ("room", q.room),
                                                 ("landmark", q.landmark), ("attribute", q.attribute),
                                                 ("relation", q.relation), ("scope", q.scope)) if v)
    return f"Question {q.qid}: {q.text}\nOptions: {'; '.join(opts)}\nReading: {reading}"


#: The fields of a snapshot that belong to one question; the rest (memory and map) is shared by a batch.
_PER_QUESTION = ("qid", "items")


def render_retrieved(ev: EvidenceSnapshot) -> str:
    if not ev.items:
        return "Retrieved views: none"
    lines = ["Retrieved views:"]
    lines.extend(f"- step {i.step} in {i.room} (score {i.score:.2f}): {i.caption}" for i in ev.items)
    return "\n".join(lines)


_TRACK_COLUMNS = ("track_id", "label", "confidence", "position", "room", "n_views", "attributes", "label_views",
                  "mean_logit")


def pack_evidence(ev: EvidenceSnapshot) -> dict:
    """A snapshot as JSON data, its object tracks as a table (columns once, one row per track)."""
    d = ev.model_dump(mode="json")
    d["tracks"] = {"columns": list(_TRACK_COLUMNS), "rows": [[t[c] for c in _TRACK_COLUMNS] for t in d["tracks"]]}
    return d


def unpack_evidence(d: dict) -> EvidenceSnapshot:
    """The inverse of ``pack_evidence``."""
    table = d["tracks"]
    tracks = [dict(zip(table["columns"], row, strict=True)) for row in table["rows"]]
    return EvidenceSnapshot.model_validate({**d, "tracks": tracks})


def assess_request(reqs: Sequence[AssessRequest]) -> tuple[str, dict]:
    """Text and data of a batched assessment: each question with its retrieved views, and each distinct
    memory (objects, views per room, map) once, referenced by number (a batch usually shares one)."""
    memories: list[dict] = []
    texts: list[str] = []
    questions = []
    for r in reqs:
        ev = pack_evidence(r.evidence)
        shared = {k: v for k, v in ev.items() if k not in _PER_QUESTION}
        if shared not in memories:
            memories.append(shared)
            texts.append(render_memory(r.evidence))
        idx = memories.index(shared)
        questions.append({"question": r.question.model_dump(mode="json"), "memory": idx,
                          **{k: ev[k] for k in _PER_QUESTION}})
    parts = [f"{render_question(r.question)}\nUses memory {q['memory']}.\n{render_retrieved(r.evidence)}"
             for r, q in zip(reqs, questions, strict=True)]
    parts += [f"Memory {i}: {t}" for i, t in enumerate(texts)]
    return "\n\n".join(parts), {"questions": questions, "memories": memories}


def assess_snapshots(data: dict) -> list[tuple[dict, EvidenceSnapshot]]:
    """The (question dict, snapshot) pairs of an ``assess_request`` data block (the inverse)."""
    return [(q["question"], unpack_evidence({**data["memories"][q["memory"]], **{k: q[k] for k in _PER_QUESTION}}))
            for q in data["questions"]]


def render_memory(ev: EvidenceSnapshot) -> str:
    lines = [f"(version {ev.memory_version}) remembered objects ({ev.track_scope}, "
             f"confidence >= {ev.track_floor:g}):"]
    for t in ev.tracks:
        attrs = ", ".join(f"{k} {v} ({s:.2f})" for k, (v, s) in sorted(t.attributes.items()))
        lines.append(f"- #{t.track_id} {t.label} conf {t.confidence:.2f} at ({t.position[0]:.1f}, "
                     f"{t.position[1]:.1f}, {t.position[2]:.1f}) in {t.room or 'unknown room'}, "
                     f"{t.n_views} views ({t.label_views} as {t.label}, mean detector logit {t.mean_logit:+.2f})"
                     f"{'; ' + attrs if attrs else ''}")
    if ev.views_per_room:
        lines.append("Views per room: " + ", ".join(f"{r} {n}" for r, n in sorted(ev.views_per_room.items())))
    m = ev.map
    lines.append(f"Map after step {m.step}: explored {m.explored_m2:.1f} m2; rooms seen: "
                 f"{', '.join(m.rooms_seen) or 'none'}")
    rooms = sorted(set(m.room_explored_m2) | set(m.open_frontier_m2))
    if rooms:
        lines.append("Coverage per room (m2 seen / m2 still behind its frontiers): " + ", ".join(
            f"{r} {m.room_explored_m2.get(r, 0.0):.1f} / {m.open_frontier_m2.get(r, 0.0):.1f}" for r in rooms))
    for f in m.frontiers:
        lines.append(f"- frontier at ({f.centroid[0]:.1f}, {f.centroid[1]:.1f}) opens {f.gain_m2:.1f} m2, room "
                     f"{f.room or 'unknown'}{', dead end' if f.blocked else ''}")
    if m.dead_ends:
        lines.append("Dead ends: " + ", ".join(f"({x:.1f}, {y:.1f})" for x, y in m.dead_ends))
    return "\n".join(lines)


def rendered(text: str, data: dict, evidence: Sequence[EvidenceSnapshot] = (),
             blobs: BlobStore | None = None) -> Rendered:
    """The user message: ``text``, the JSON data block, and the images of the evidence's retrieved views."""
    blob = json.dumps(data, sort_keys=True, separators=(",", ":"))
    body = f"{text}\n\nThe same request as data:\n```json\n{blob}\n```"
    images: list[dict] = []
    hashes: list[str] = []
    if blobs is not None:
        for ev in evidence:
            for item in ev.items:
                got = _png(blobs, item.image) if item.image else None
                if got is None or got[0] in hashes:
                    continue
                hashes.append(got[0])
                url = "data:image/png;base64," + base64.b64encode(got[1]).decode()
                images.append({"type": "image_url", "image_url": {"url": url}})
    return Rendered(body, tuple(images), tuple(hashes))


def data_block(text: str) -> dict:
    """The JSON data block of a rendered request (the inverse of ``rendered`` for the data)."""
    m = _BLOCK.search(text)
    if m is None:
        raise ValueError("no JSON data block in the request")
    return json.loads(m.group(1))
