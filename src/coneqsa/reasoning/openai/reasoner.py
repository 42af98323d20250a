"""The reasoner port on an OpenAI-compatible model: ``assess`` and ``advise`` (Finishing, Stopping,
Answering, frontier relevance), and the Parser's roles (structure, urgency, dependencies).

Each batched call is one request: every waiting question of an ``assess`` call, or every frontier of
an ``advise`` call, goes in one message (``max_batch`` splits a very large batch into requests sent
concurrently, at most ``concurrency`` at once). A call whose reply stays unusable after the retries
is answered by the symbolic reasoner instead, for that call only, and its record says why.

Roles on one endpoint and model may share a request (``RoleCaller`` of a combined role, see
``schemas.COMBINED_PARTS``): the Parser's parse, urgency and dependencies of one new question
(``OpenAIParser.understand``), and the Stopping Module's check of the explored question with the
Finishing Module's re-check of the waiting ones, at the same memory version
(``OpenAIReasoner.assess_with_recheck``). Each part of the reply is validated on its own; a part that
fails falls back alone.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from typing import Any

from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS
from coneqsa.protocol.blobs import BlobStore
from coneqsa.protocol.evidence import EvidenceSnapshot, QuestionView
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.openai.caller import CallSink, Parts, RoleCaller
from coneqsa.reasoning.openai.errors import ModelReplyError
from coneqsa.reasoning.openai.render import (
    Rendered,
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
    load_json,
    parse_reply,
    parse_value,
)
from coneqsa.reasoning.parsing import ParsedQuestion
from coneqsa.reasoning.port import Assessment, AssessRequest, ExplorationAdvice, FrontierCandidate, QuestionParser
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.reasoning.urgency import UrgencyEstimator
from coneqsa.reasoning.vocabulary import split_inline_choices

__all__ = ["OpenAIDependencies", "OpenAIParser", "OpenAIReasoner", "OpenAIUrgency", "parsed_dict"]


def _valid_letters(q: QuestionView) -> list[str]:
    return [LETTERS[i] for i, c in enumerate(q.choices) if c.strip() != DUMMY_CHOICE]


def _assessments(got: AssessReply, reqs: Sequence[AssessRequest]) -> list[Assessment]:
    """The reply's answers, checked against the requests (each question once, in order, a valid letter)."""
    if [a.qid for a in got.answers] != [r.question.qid for r in reqs]:
        raise ModelReplyError("the reply does not answer each question once, in order", "off-schema")
    for r, a in zip(reqs, got.answers, strict=True):
        if a.letter not in _valid_letters(r.question):
            raise ModelReplyError(f"{a.qid}: {a.letter} is not one of its options", "invalid-option")
    return [Assessment(a.letter, float(a.confidence), a.reason) for a in got.answers]


def _depends_on(got: DependenciesReply, known: Sequence[str]) -> list[str]:
    if any(q not in known for q in got.depends_on) or len(set(got.depends_on)) != len(got.depends_on):
        raise ModelReplyError(f"depends_on {got.depends_on} names qids outside the earlier questions",
                              "invalid-option")
    return [q for q in known if q in got.depends_on]


def split_parts(text: str, checks: dict[str, Callable[[object], Any]]) -> Parts:
    """A combined reply, each role's part through its check. A reply that is not an object of those
    parts, or of which no part validates, is unusable as a whole (``ModelReplyError``: it is retried)."""
    data = load_json(text)
    if not isinstance(data, dict) or set(data) - set(checks):
        raise ModelReplyError(f"the reply is not an object of the parts {sorted(checks)}", "off-schema")
    values: dict[str, Any] = {}
    faults: dict[str, str] = {}
    for role, check in checks.items():
        try:
            if role not in data:
                raise ModelReplyError(f"the reply has no {role!r} part", "off-schema")
            values[role] = check(data[role])
        except ModelReplyError as exc:
            faults[role] = exc.fault
    if not values:
        raise ModelReplyError("no part of the reply is usable", next(iter(faults.values())))
    return Parts(values, faults)


class OpenAIReasoner:
    """``assess`` and ``advise`` through one role's model; the symbolic reasoner is the fallback."""

    def __init__(self, caller: RoleCaller, sink: CallSink, *, blobs: BlobStore | None = None,
                 fallback: SymbolicReasoner | None = None, max_batch: int | None = None,
                 recheck: RoleCaller | None = None) -> None:
        self.caller, self.sink, self.blobs = caller, sink, blobs
        self.fallback = fallback or SymbolicReasoner()
        self.max_batch = max_batch
        self.recheck = recheck  # the stop_recheck caller: the finishing role is on this model too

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
        value = self.caller.call(msg, len(reqs), lambda reply: _assessments(parse_reply(reply, AssessReply), reqs),
                                 sink)
        return value if value is not None else self.fallback.assess(reqs)

    def assess_with_recheck(self, own: AssessRequest,
                            waiting: Sequence[AssessRequest]) -> tuple[Assessment, list[Assessment] | None]:
        """The stop check of ``own`` and the finishing role's assessments of ``waiting`` (same memory
        version), in one ``stop_recheck`` request; the second is None when its part failed (the
        Finishing Module then asks its own model). Needs ``recheck`` (else: ``own`` alone)."""
        if self.recheck is None or not waiting:
            return self.assess([own])[0], None
        reqs = [own, *waiting]
        text, data = assess_request(reqs)
        data["roles"] = {"stopping": [own.question.qid], "finishing": [r.question.qid for r in waiting]}
        text = (f"Explored question (stopping): {own.question.qid}; waiting questions (finishing): "
                f"{', '.join(r.question.qid for r in waiting)}\n\n{text}")
        msg = rendered(text, data, [r.evidence for r in reqs], self.blobs)
        checks = {"stopping": lambda d: _assessments(parse_value(d, AssessReply), [own]),
                  "finishing": lambda d: _assessments(parse_value(d, AssessReply), waiting)}
        value = self.recheck.call(msg, len(reqs), lambda reply: split_parts(reply, checks), self.sink)
        got = value.values if value is not None else {}
        stop = got["stopping"][0] if "stopping" in got else self.fallback.assess([own])[0]
        return stop, got.get("finishing")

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
    symbolic Parser is the fallback. With ``combined`` (the ``understand`` caller: parse, urgency and
    dependencies on one model), ``understand`` asks all three of one new question in one request."""

    def __init__(self, caller: RoleCaller, sink: CallSink, urgency: UrgencyEstimator,
                 fallback: QuestionParser, combined: RoleCaller | None = None) -> None:
        self.caller, self.sink, self.urgency, self.fallback = caller, sink, urgency, fallback
        self.combined = combined

    def parse(self, text: str, choices: Sequence[str] = ()) -> ParsedQuestion:
        msg = _question_message(text, choices)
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
        return self._parsed(got, urgency, text, choices)

    def understand(self, qid: str, text: str, choices: Sequence[str],
                   earlier: Sequence[tuple[str, ParsedQuestion]]) -> tuple[ParsedQuestion, list[str]]:
        """The new question ``qid`` parsed, with its urgency, and the earlier questions it depends on, from
        one ``understand`` request; each part that fails falls back alone (symbolic parse, the urgency
        estimator's own fallback, the dependency rule)."""
        assert self.combined is not None, "understand needs the combined caller"
        opts = "; ".join(f"{LETTERS[i]}) {c}" for i, c in enumerate(choices))
        listing = "\n".join(f"- {q}: kind {o.kind}, object {o.object}, room {o.room}" for q, o in earlier)
        msg = rendered(f"New question {qid}: {text}\nOptions: {opts}\nEarlier questions:\n{listing or 'none'}",
                       {"qid": qid, "text": text, "choices": list(choices),
                        "earlier": [parsed_dict(q, o) for q, o in earlier]})
        known = [q for q, _ in earlier if q != qid]
        checks = {"parse": lambda d: parse_value(d, ParseReply),
                  "urgency": lambda d: float(parse_value(d, UrgencyReply).urgency),
                  "dependencies": lambda d: _depends_on(parse_value(d, DependenciesReply), known)}
        value = self.combined.call(msg, 1 + len(earlier), lambda r: split_parts(r, checks), self.sink)
        got = value.values if value is not None else {}
        if "urgency" in got:
            urgency = got["urgency"]
        else:
            own = self.urgency.fallback if isinstance(self.urgency, OpenAIUrgency) else self.urgency
            urgency = own.estimate(split_inline_choices(text)[0])
        p = self._parsed(got.get("parse"), urgency, text, choices)
        deps = got["dependencies"] if "dependencies" in got else infer_dependencies((qid, p), earlier)
        return p, deps

    def _parsed(self, got: ParseReply | None, urgency: float, text: str, choices: Sequence[str]) -> ParsedQuestion:
        if got is None:
            p = self.fallback.parse(text, choices)
            return p if p.urgency == urgency else replace(p, urgency=urgency)
        return ParsedQuestion(kind=got.kind, targets=frozenset(got.targets), object=got.object, room=got.room,
                              room_type=got.room_type, landmark=got.landmark, attribute=got.attribute,
                              relation=got.relation, scope=got.scope, urgency=urgency, asks=got.asks,
                              grounded=got.grounded, unknown=got.unknown, negated=got.negated)


def _question_message(text: str, choices: Sequence[str]) -> Rendered:
    opts = "; ".join(f"{LETTERS[i]}) {c}" for i, c in enumerate(choices))
    return rendered(f"Question: {text}\nOptions: {opts}", {"text": text, "choices": list(choices)})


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
        value = self.caller.call(rendered(text, data), len(earlier),
                                 lambda reply: _depends_on(parse_reply(reply, DependenciesReply), known), self.sink)
        return value if value is not None else infer_dependencies(new, earlier)
