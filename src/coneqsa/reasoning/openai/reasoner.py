"""The reasoner port on an OpenAI-compatible model: ``assess`` and ``advise`` (Finishing, Stopping,
Answering, frontier relevance), and the Parser's roles (structure, urgency, dependencies).

Each batched call is one request: every waiting question of an ``assess`` call, or every frontier of
an ``advise`` call, goes in one message (``max_batch`` splits a very large batch into requests sent
concurrently, at most ``concurrency`` at once). A call whose reply stays unusable after the retries
is answered by the symbolic reasoner instead, for that call only, and its record says why.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS
from coneqsa.protocol.blobs import BlobStore
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.openai.caller import CallSink, RoleCaller
from coneqsa.reasoning.openai.errors import ModelReplyError
from coneqsa.reasoning.openai.render import (
    assess_request,
    pack_evidence,
    render_memory,
    render_question,
    render_retrieved,
    rendered,
)
from coneqsa.reasoning.openai.schemas import (
    AdviseReply,
    AssessReply,
    DependenciesReply,
    ParseReply,
    UrgencyReply,
    parse_reply,
)
from coneqsa.reasoning.parsing import ParsedQuestion
from coneqsa.reasoning.port import Assessment, AssessRequest, ExplorationAdvice, FrontierCandidate, QuestionParser
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.reasoning.urgency import UrgencyEstimator
from coneqsa.reasoning.vocabulary import split_inline_choices

__all__ = ["OpenAIDependencies", "OpenAIParser", "OpenAIReasoner", "OpenAIUrgency", "parsed_dict"]


def _valid_letters(q: QuestionView) -> list[str]:
    return [LETTERS[i] for i, c in enumerate(q.choices) if c.strip() != DUMMY_CHOICE]


class OpenAIReasoner:
    """``assess`` and ``advise`` through one role's model; the symbolic reasoner is the fallback."""

    def __init__(self, caller: RoleCaller, sink: CallSink, *, blobs: BlobStore | None = None,
                 fallback: SymbolicReasoner | None = None, max_batch: int | None = None) -> None:
        self.caller, self.sink, self.blobs = caller, sink, blobs
        self.fallback = fallback or SymbolicReasoner()
        self.max_batch = max_batch

    @property
    def reuse_key(self) -> tuple[str, str, float]:
        """The model this reasoner asks: reasoners with equal keys may reuse each other's assessments
        of the same question and evidence (``runtime.calls``)."""
        ep = self.caller.client.endpoint
        return (ep.base_url, ep.model, ep.temperature)

    def assess(self, requests: Sequence[AssessRequest]) -> list[Assessment]:
        reqs = list(requests)
        if not reqs:
            return []
        size = self.max_batch or len(reqs)
        chunks = [reqs[i:i + size] for i in range(0, len(reqs), size)]
        if len(chunks) == 1:
            return self._assess_chunk(chunks[0], self.sink)
        sinks = [self.sink.child() for _ in chunks]
        with ThreadPoolExecutor(max_workers=self.caller.client.endpoint.concurrency) as pool:
            parts = list(pool.map(self._assess_chunk, chunks, sinks))
        self.sink.adopt(sinks)
        return [a for part in parts for a in part]

    def _assess_chunk(self, reqs: list[AssessRequest], sink: CallSink) -> list[Assessment]:
        msg = rendered(*assess_request(reqs), [r.evidence for r in reqs], self.blobs)

        def validate(reply: str) -> list[Assessment]:
            got = parse_reply(reply, AssessReply)
            if [a.qid for a in got.answers] != [r.question.qid for r in reqs]:
                raise ModelReplyError("the reply does not answer each question once, in order", "off-schema")
            for r, a in zip(reqs, got.answers, strict=True):
                if a.letter not in _valid_letters(r.question):
                    raise ModelReplyError(f"{a.qid}: {a.letter} is not one of its options", "invalid-option")
            return [Assessment(a.letter, float(a.confidence), a.reason) for a in got.answers]

        value = self.caller.call(msg, len(reqs), validate, sink)
        return value if value is not None else self.fallback.assess(reqs)

    def advise(self, question: QuestionView, frontiers: Sequence[FrontierCandidate],
               evidence: EvidenceSnapshot) -> ExplorationAdvice:
        cands = list(frontiers)
        listing = "\n".join(f"{i}. frontier at ({f.centroid[0]:.1f}, {f.centroid[1]:.1f}) in "
                            f"{f.room or 'unknown room'}, opening {f.opening:.2f}" for i, f in enumerate(cands))
        text = (f"{render_question(question)}\n{render_retrieved(evidence)}\n{render_memory(evidence)}\n"
                f"Candidate frontiers:\n{listing or 'none'}")
        data = {"question": question.model_dump(mode="json"), "evidence": pack_evidence(evidence),
                "frontiers": [{"centroid": list(f.centroid), "room": f.room, "opening": f.opening} for f in cands]}
        msg = rendered(text, data, [evidence], self.blobs)

        def validate(reply: str) -> ExplorationAdvice:
            got = parse_reply(reply, AdviseReply)
            if len(got.relevance) != len(cands) or any(not 0.0 <= x <= 1.0 for x in got.relevance):
                raise ModelReplyError(f"expected {len(cands)} relevances in [0, 1], got {got.relevance}",
                                      "off-schema")
            return ExplorationAdvice(tuple(float(x) for x in got.relevance), bool(got.visit_room))

        value = self.caller.call(msg, len(cands), validate, self.sink)
        return value if value is not None else self.fallback.advise(question, cands, evidence)


def parsed_dict(qid: str, p: ParsedQuestion) -> dict:
    """A parsed question as the plain data a dependency request carries."""
    return {"qid": qid, "kind": p.kind, "targets": sorted(p.targets), "object": p.object, "room": p.room,
            "room_type": p.room_type, "landmark": p.landmark, "attribute": p.attribute, "relation": p.relation,
            "scope": p.scope, "urgency": p.urgency, "asks": p.asks, "grounded": p.grounded, "unknown": p.unknown,
            "negated": p.negated}


class OpenAIUrgency:
    """The urgency role (an ``UrgencyEstimator``) on a model; the text classifier is the fallback."""

    def __init__(self, caller: RoleCaller, sink: CallSink, fallback: UrgencyEstimator) -> None:
        self.caller, self.sink, self.fallback = caller, sink, fallback

    def estimate(self, text: str) -> float:
        return self.estimate_into(text, self.sink)

    def estimate_into(self, text: str, sink: CallSink) -> float:
        msg = rendered(f"Question: {text}", {"text": text})
        value = self.caller.call(msg, 1, lambda r: float(parse_reply(r, UrgencyReply).urgency), sink)
        return value if value is not None else self.fallback.estimate(text)


class OpenAIParser:
    """The parse role on a model (kind, targets, object, room, ...); urgency from ``urgency``; the
    symbolic Parser is the fallback."""

    def __init__(self, caller: RoleCaller, sink: CallSink, urgency: UrgencyEstimator,
                 fallback: QuestionParser) -> None:
        self.caller, self.sink, self.urgency, self.fallback = caller, sink, urgency, fallback

    def parse(self, text: str, choices: Sequence[str] = ()) -> ParsedQuestion:
        opts = "; ".join(f"{LETTERS[i]}) {c}" for i, c in enumerate(choices))
        msg = rendered(f"Question: {text}\nOptions: {opts}", {"text": text, "choices": list(choices)})
        body, _ = split_inline_choices(text)  # urgency reads the question sentence, as the Parser's does
        if isinstance(self.urgency, OpenAIUrgency):  # two independent requests: send them together
            sinks = [self.sink.child(), self.sink.child()]
            with ThreadPoolExecutor(max_workers=2) as pool:
                fp = pool.submit(self.caller.call, msg, 1, lambda r: parse_reply(r, ParseReply), sinks[0])
                fu = pool.submit(self.urgency.estimate_into, body, sinks[1])
                got, urgency = fp.result(), fu.result()
            self.sink.adopt(sinks)
        else:
            got = self.caller.call(msg, 1, lambda r: parse_reply(r, ParseReply), self.sink)
            urgency = self.urgency.estimate(body)
        if got is None:
            p = self.fallback.parse(text, choices)
            return p if p.urgency == urgency else replace(p, urgency=urgency)
        return ParsedQuestion(kind=got.kind, targets=frozenset(got.targets), object=got.object, room=got.room,
                              room_type=got.room_type, landmark=got.landmark, attribute=got.attribute,
                              relation=got.relation, scope=got.scope, urgency=urgency, asks=got.asks,
                              grounded=got.grounded, unknown=got.unknown, negated=got.negated)


class OpenAIDependencies:
    """The dependencies role (a ``DependencyInferer``) on a model; the offline rule is the fallback."""

    def __init__(self, caller: RoleCaller, sink: CallSink) -> None:
        self.caller, self.sink = caller, sink

    def infer(self, new: tuple[str, ParsedQuestion], earlier: Sequence[tuple[str, ParsedQuestion]]) -> list[str]:
        if not earlier:
            return []
        qid, p = new
        text = (f"New question {qid}: kind {p.kind}, object {p.object}, room {p.room}\nEarlier questions:\n"
                + "\n".join(f"- {q}: kind {o.kind}, object {o.object}, room {o.room}" for q, o in earlier))
        data = {"new": parsed_dict(qid, p), "earlier": [parsed_dict(q, o) for q, o in earlier]}
        known = [q for q, _ in earlier if q != qid]

        def validate(reply: str) -> list[str]:
            got = parse_reply(reply, DependenciesReply).depends_on
            if any(q not in known for q in got) or len(set(got)) != len(got):
                raise ModelReplyError(f"depends_on {got} names qids outside the earlier questions", "invalid-option")
            return [q for q in known if q in got]

        value = self.caller.call(rendered(text, data), len(earlier), validate, self.sink)
        return value if value is not None else infer_dependencies(new, earlier)
