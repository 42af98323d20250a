"""A test double that ships with the package: a chat-completions server that answers as the symbolic
reasoner would, by decoding the request's JSON data block and running the offline roles on it.

``symbolic_completion(body)`` turns one request body into a chat completion (role from the
``response_format`` schema name and the system prompt); ``SymbolicServer`` serves it over HTTP on
loopback (stdlib ``http.server``, threaded), or answers every request with one HTTP status
(``fail_status=500``) to exercise the fallbacks. ``garbage_completion`` is the opposite double: a
well-formed chat completion whose content no role can use (``GARBAGE`` kinds: text that is not JSON, JSON
off every role's schema, letters outside the question's options). Token counts are a rough 4
characters per token.
"""

from __future__ import annotations

import json
import threading
from dataclasses import replace
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

from coneqsa.dataset.schema import DUMMY_CHOICE, LETTERS
from coneqsa.protocol.evidence import QuestionView
from coneqsa.reasoning.dependencies import infer_dependencies
from coneqsa.reasoning.openai.render import assess_snapshots, data_block, unpack_evidence
from coneqsa.reasoning.openai.schemas import load_prompt
from coneqsa.reasoning.parsing import ParsedQuestion, Parser
from coneqsa.reasoning.port import AssessRequest, FrontierCandidate
from coneqsa.reasoning.recalibration import Recalibration
from coneqsa.reasoning.symbolic import SymbolicReasoner
from coneqsa.reasoning.urgency import UrgencyClassifier
from coneqsa.reasoning.vocabulary import split_inline_choices

__all__ = ["GARBAGE", "SymbolicServer", "completion", "garbage_completion", "request_role", "request_text",
           "server_reasoner", "symbolic_completion"]

_ROLES = ("finishing", "stopping", "answering", "frontier_relevance", "parse", "urgency", "dependencies", "captions",
          "understand", "stop_recheck")
#: The kinds of unusable content ``garbage_completion`` gives, and the fault each is recorded as.
GARBAGE: dict[str, str] = {"text": "malformed", "schema": "off-schema", "letter": "invalid-option"}


def request_text(body: dict) -> str:
    """The text of the request's last user message (its text part when it has images)."""
    content = body["messages"][-1]["content"]
    if isinstance(content, str):
        return content
    return "".join(p.get("text", "") for p in content if p.get("type") == "text")


def request_role(body: dict) -> str:
    system = body["messages"][0]["content"]
    for role in _ROLES:
        if load_prompt(role).system == system:
            return role
    raise ValueError("unknown system prompt")


def completion(content: str, body: dict | None = None) -> dict:
    """A chat completion carrying ``content``, with usage estimated from the request's size."""
    prompt = len(json.dumps(body)) // 4 if body is not None else 0
    return {"id": "cmpl-test", "object": "chat.completion", "created": 0, "model": (body or {}).get("model", "m"),
            "choices": [{"index": 0, "finish_reason": "stop",
                         "message": {"role": "assistant", "content": content}}],
            "usage": {"prompt_tokens": prompt, "completion_tokens": len(content) // 4 + 1,
                      "total_tokens": prompt + len(content) // 4 + 1}}


def _parsed(d: dict[str, Any]) -> tuple[str, ParsedQuestion]:
    return d["qid"], ParsedQuestion(kind=d["kind"], targets=frozenset(d["targets"]), object=d["object"],
                                    room=d["room"], room_type=d["room_type"], landmark=d["landmark"],
                                    attribute=d["attribute"], relation=d["relation"], scope=d["scope"],
                                    urgency=d["urgency"], asks=d["asks"], grounded=d["grounded"],
                                    unknown=d["unknown"], negated=d["negated"])


def server_reasoner() -> SymbolicReasoner:
    """The reasoner the test servers answer with: coneqsa's own on the realistic sheet, with that setting's
    fitted curves (what an embedded coneqsa episode runs), so a delegating model equals the embedded bench."""
    return SymbolicReasoner(recalibration=Recalibration.shipped("realistic", True))


class _Symbolic:
    def __init__(self) -> None:
        self.reasoner = server_reasoner()
        self.urgency = UrgencyClassifier.from_examples()
        self.parser = Parser(self.urgency)

    def _assess(self, data: dict) -> dict[str, dict]:
        reqs = [AssessRequest(QuestionView.model_validate(q), ev) for q, ev in assess_snapshots(data)]
        return {r.question.qid: {"qid": r.question.qid, "letter": a.letter, "confidence": a.confidence,
                                 "reason": a.reason} for r, a in zip(reqs, self.reasoner.assess(reqs), strict=True)}

    def _parse(self, data: dict) -> tuple[ParsedQuestion, dict]:
        p = self.parser.parse(data["text"], data["choices"])
        return p, {"kind": p.kind, "targets": sorted(p.targets), "object": p.object, "room": p.room,
                   "room_type": p.room_type, "landmark": p.landmark, "attribute": p.attribute,
                   "relation": p.relation, "scope": p.scope, "asks": p.asks, "grounded": p.grounded,
                   "unknown": p.unknown, "negated": p.negated}

    def answer(self, body: dict) -> dict:
        role, data = request_role(body), data_block(request_text(body))
        if role in ("finishing", "stopping", "answering"):
            out = {"answers": list(self._assess(data).values())}
        elif role == "stop_recheck":  # one assessment per question, split by the role each was asked for
            got = self._assess(data)
            out = {r: {"answers": [got[q] for q in qids]} for r, qids in data["roles"].items()}
        elif role == "understand":  # as the parse, urgency and dependency roles would answer one by one
            p, parsed = self._parse(data)
            urgency = self.urgency.estimate(split_inline_choices(data["text"])[0])
            deps = infer_dependencies((data["qid"], replace(p, urgency=urgency)), [_parsed(e) for e in data["earlier"]])
            out = {"parse": parsed, "urgency": {"urgency": urgency}, "dependencies": {"depends_on": deps}}
        elif role == "frontier_relevance":
            cands = [FrontierCandidate(tuple(f["centroid"]), f["room"], f["opening"]) for f in data["frontiers"]]
            adv = self.reasoner.advise(QuestionView.model_validate(data["question"]), cands,
                                       unpack_evidence(data["evidence"]))
            out = {"relevance": list(adv.relevance), "visit_room": adv.visit_room}
        elif role == "parse":
            out = self._parse(data)[1]
        elif role == "urgency":
            out = {"urgency": self.urgency.estimate(data["text"])}
        elif role == "captions":  # no eyes: what the offline LabelCaptioner would say, room unknown
            labels = ", ".join(d["label"] for d in data["detections"]) or "nothing recognised"
            out = {"room": "unknown", "caption": f"A view with {labels}.",
                   "attributes": [{"color": None, "state": None} for _ in data["detections"]]}
        else:
            out = {"depends_on": infer_dependencies(_parsed(data["new"]), [_parsed(e) for e in data["earlier"]])}
        return completion(json.dumps(out), body)


def symbolic_completion(body: dict, _cache: dict[str, _Symbolic] = {}) -> dict:  # noqa: B006 - one per process
    """The chat completion the symbolic reasoner gives for one request body."""
    if "r" not in _cache:
        _cache["r"] = _Symbolic()
    return _cache["r"].answer(body)


def _outside(question: dict) -> str:
    """A letter the question does not offer: a padding option's, else one past the last."""
    pads = [LETTERS[i] for i, c in enumerate(question["choices"]) if c.strip() == DUMMY_CHOICE]
    return pads[0] if pads else "E"


def garbage_completion(body: dict, kind: str) -> dict:
    """A chat completion whose content fails validation for the request's role: ``kind`` "text" (not
    JSON), "schema" (an object of none of the role's fields) or "letter" (each question answered with a
    letter outside its options: "invalid-option", or "off-schema" where only "E" is outside; a role that
    answers no question gets the "schema" garbage)."""
    if kind == "text":
        return completion("I think the answer is probably A.", body)
    role = request_role(body)
    if kind == "letter" and role in ("finishing", "stopping", "answering", "stop_recheck"):
        data = data_block(request_text(body))
        answers = {x["question"]["qid"]: {"qid": x["question"]["qid"], "letter": _outside(x["question"]),
                                          "confidence": 0.9, "reason": "sure"} for x in data["questions"]}
        if role == "stop_recheck":
            out: dict = {r: {"answers": [answers[q] for q in qids]} for r, qids in data["roles"].items()}
        else:
            out = {"answers": list(answers.values())}
        return completion(json.dumps(out), body)
    if kind not in GARBAGE:
        raise ValueError(f"unknown garbage kind {kind!r}; known: {', '.join(GARBAGE)}")
    return completion(json.dumps({"answer": "A", "note": "not what was asked"}), body)


class SymbolicServer:
    """``with SymbolicServer() as url:`` a loopback chat-completions server at ``url`` (``.../v1``)."""

    def __init__(self, *, fail_status: int | None = None) -> None:
        self.fail_status = fail_status
        self.requests = 0
        self._lock = threading.Lock()
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *args: object) -> None:
                pass

            def do_POST(self) -> None:
                body = json.loads(self.rfile.read(int(self.headers.get("content-length", 0))))
                with outer._lock:
                    outer.requests += 1
                if outer.fail_status is not None:
                    status, reply = outer.fail_status, {"error": {"message": "scripted failure"}}
                else:
                    status, reply = 200, symbolic_completion(body)
                data = json.dumps(reply).encode()
                self.send_response(status)
                self.send_header("content-type", "application/json")
                self.send_header("content-length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

        self._server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self._thread = threading.Thread(target=self._server.serve_forever, daemon=True)

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self._server.server_address[1]}/v1"

    def __enter__(self) -> str:
        self._thread.start()
        return self.url

    def __exit__(self, *exc: object) -> None:
        self._server.shutdown()
        self._server.server_close()
