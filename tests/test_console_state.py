"""The console's picture and feed without a server: the status each event gives a question, the numbered changes
a reconnecting page resumes from, the form's checks (the very ones of `coneqsa ask`), the token."""

from __future__ import annotations

import asyncio
import json
import threading

import pytest

from coneqsa.console.access import Access
from coneqsa.console.events import Feed, House, parse_event_id
from coneqsa.console.forms import MAX_BODY, AskForm, Refusal, read_form
from coneqsa.console.state import Board, Robot
from coneqsa.errors import ValidationError
from coneqsa.protocol.evidence import EvidenceSnapshot, TrackView
from coneqsa.protocol.messages import (
    Answered,
    DirectlyAnswered,
    Enqueued,
    EvidenceProvided,
    Preempted,
    QuestionAsked,
    QuestionParsed,
    Selected,
    StepTaken,
)
from coneqsa.runtime.live import EventNotes, evidence_lines
from coneqsa.runtime.live_events import LiveEvent
from coneqsa.runtime.redis.live_entry import question_problems

PAD = "(Do not choose this option)"


def _ev(msg, **kw) -> LiveEvent:
    return LiveEvent(msg.id or "x", msg, **kw)


def _asked(qid: str, t: float = 0.0, user: str | None = "alice") -> LiveEvent:
    return _ev(QuestionAsked(t=t, qid=qid, text=f"question {qid}", choices=("Yes", "No", PAD, PAD), user=user))


def test_a_question_goes_waiting_selected_preempted_and_answered_after_exploring():
    b = Board(Robot(1.0, 2.0, 0.0))
    b.apply(_asked("a-1"))
    assert b.cards["a-1"].status == "waiting" and b.cards["a-1"].choices == ("Yes", "No")
    b.apply(_ev(QuestionParsed(t=0, qid="a-1", urgency=0.3, scope="global", kind="existence")))
    b.apply(_ev(Enqueued(t=0, qid="a-1", priority=0.5, status="ready")))
    change = b.apply(_ev(Selected(t=0, qid="a-1", priorities={"a-1": 0.6})))
    assert b.cards["a-1"].status == "selected" and b.cards["a-1"].priority == 0.6
    assert [q["qid"] for q in change["questions"]] == ["a-1"]
    step = b.apply(_ev(StepTaken(t=10, qid="a-1", step=1, pose=(3.0, 4.0, 1.5), target=(5.0, 4.0),
                                 frontiers=((6.0, 6.0),))))
    assert step["path_add"] == [3.0, 4.0, "a-1"] and step["robot"]["frontiers"] == ((6.0, 6.0),)
    b.apply(_asked("b-2", t=10, user="bob"))
    b.apply(_ev(Preempted(t=10, qid="a-1", by="b-2")))
    assert b.cards["a-1"].status == "preempted" and b.cards["a-1"].preempted_by == "b-2"
    b.apply(_ev(Selected(t=10, qid="b-2", priorities={"b-2": 2.0, "a-1": 0.7})))
    assert b.cards["a-1"].priority == 0.7 and b.cards["a-1"].status == "preempted"
    b.apply(_ev(Selected(t=20, qid="a-1", priorities={"a-1": 0.8})))
    done = b.apply(_ev(Answered(t=30, qid="a-1", answer="B", confidence=0.9), steps=1, evidence=("saw it",)))
    card = b.cards["a-1"]
    assert (card.status, card.answer, card.answer_text, card.steps, card.evidence) == (
        "answered after exploring", "B", "No", 1, ("saw it",))
    assert done["t"] == 30 and b.step == 1 and b.path == [(1.0, 2.0, None), (3.0, 4.0, "a-1")]
    assert card.color != b.cards["b-2"].color  # one colour per question, by arrival


def test_a_direct_answer_and_a_refusal_have_their_own_status():
    b = Board(Robot(0.0, 0.0, 0.0))
    b.apply(_asked("q-1"))
    b.apply(_ev(DirectlyAnswered(t=0, qid="q-1", confidence=0.95)))
    assert b.cards["q-1"].status == "waiting"
    b.apply(_ev(Answered(t=0, qid="q-1", answer="A", confidence=0.95, direct=True), steps=0))
    assert b.cards["q-1"].status == "answered directly" and b.cards["q-1"].answer_text == "Yes"
    b.apply(LiveEvent("9-0", rejected="ask entry: qid: already used by another question", qid="q-2"))
    assert b.cards["q-2"].status == "refused" and "already used" in b.cards["q-2"].refused


def _feed(keep: int = 100_000) -> Feed:
    return Feed(House(0, "live-0"), Robot(0.0, 0.0, 0.0), keep=keep)


def test_a_page_that_reconnects_gets_exactly_what_it_missed_and_one_from_elsewhere_the_snapshot():
    feed = _feed(keep=5)
    for i in range(3):
        feed.publish(_asked(f"q-{i}"))
    assert feed.resume(None).snapshot is not None and feed.resume(None).snapshot.seq == 3
    assert feed.resume(1).snapshot is None and [u.seq for u in feed.after(1)] == [2, 3]
    assert [u.seq for u in feed.after(3)] == []
    for i in range(3, 9):  # the feed keeps 5: changes 5..9
        feed.publish(_asked(f"q-{i}"))
    assert feed.resume(4).snapshot is None and [u.seq for u in feed.after(4)] == [5, 6, 7, 8, 9]
    late = feed.resume(2)  # change 3 is gone: the whole picture instead
    assert late.snapshot is not None and late.after == 9 and len(late.snapshot.data["questions"]) == 9
    assert feed.resume(99).snapshot is not None  # a number this feed never gave
    assert parse_event_id(f"{feed.epoch}-7", feed.epoch) == 7
    assert parse_event_id("other-7", feed.epoch) is None and parse_event_id(f"{feed.epoch}-x", feed.epoch) is None
    assert parse_event_id(None, feed.epoch) is None


def test_a_stream_waiting_on_the_feed_is_woken_by_a_change_from_another_thread():
    feed = _feed()

    async def wait() -> list[int]:
        threading.Timer(0.1, lambda: feed.publish(_asked("q-1"))).start()
        got = await feed.wait_after(0, timeout_s=10.0)
        return [u.seq for u in got]

    assert asyncio.run(wait()) == [1]
    assert asyncio.run(feed.wait_after(1, timeout_s=0.05)) == []


def test_a_reset_is_a_numbered_change_holding_the_new_picture():
    feed = _feed()
    feed.publish(_asked("q-1"))
    seq = feed.reset(House(4, "live-4"), Robot(1.0, 1.0, 0.0))
    (u,) = feed.after(seq - 1)
    assert u.kind == "reset" and u.data["house"]["seed"] == 4 and u.data["questions"] == []


def _body(**kw) -> bytes:
    return json.dumps({"text": "Is the stove on?", "choices": ["Yes", "No"], "user": "alice", **kw}).encode()


def test_the_form_takes_a_good_question_and_makes_the_checks_of_coneqsa_ask():
    assert read_form(_body()) == AskForm(text="Is the stove on?", choices=["Yes", "No"], user="alice")
    for text, choices, user in (("", ["Yes", "No"], None), ("x" * 301, ["a"] * 5, "a b"), ("ding\x07", ["Yes"], None),
                                ("Is it on?\ud800", ["Yes", "No\u200b"], None)):
        got = read_form(json.dumps({"text": text, "choices": choices, "user": user}).encode())
        assert isinstance(got, Refusal) and got.status == 422
        assert [(p.field, p.reason) for p in got.problems] == [
            (p.field, p.reason) for p in question_problems(text, choices, user)]


@pytest.mark.parametrize(("body", "status", "field", "says"), [
    (b"x" * (MAX_BODY + 1), 413, "(body)", "the request is 16385 bytes; at most 16384"),
    (b'{"text": "\xff\xfe", "choices": ["a", "b"]}', 400, "(body)", "not UTF-8"),
    (b"not json", 400, "(body)", "not JSON"),
    (b"[1, 2]", 422, "(body)", "JSON object"),
    (_body(choices="Yes,No"), 422, "choices", "list of strings"),
    (_body(text=7), 422, "text", "must be a string"),
    (_body(extra=1), 422, "(a field not of a question)", "not a field"),
    (_body(choices=["a"] * 65), 422, "choices", "at most 4"),
    (_body(choices=["a", "b", "c", "d", "e"]), 422, "choices", "5 given; 2 to 4 needed"),
    (b"[" * 100_00 + b"]" * 100_00, 413, "(body)", "at most"),
])
def test_the_form_refuses_bad_bytes_with_a_status_and_the_field(body, status, field, says):
    got = read_form(body)
    assert isinstance(got, Refusal) and got.status == status
    assert got.problems[0].field == field and says in got.problems[0].reason, got.problems


def test_a_refusal_never_quotes_what_was_sent():
    secret = "hunter2-" * 30
    got = read_form(json.dumps({"text": secret, "choices": [secret], "user": secret, secret: 1}).encode())
    assert isinstance(got, Refusal) and secret[:10] not in json.dumps(got.view())


def test_the_token_is_needed_to_ask_and_to_watch_only_when_private():
    open_, private = Access("t" * 20), Access("t" * 20, private=True)
    assert open_.allows("t" * 20) and not open_.allows("t" * 19) and not open_.allows(None)
    assert open_.may_watch(None) and not private.may_watch(None) and private.may_watch("t" * 20)
    assert open_.shown({"authorization": "Bearer abc"}, {}) == "abc"
    assert open_.shown({"x-coneqsa-token": "def"}, {"token": "ghi"}) == "def"
    assert open_.shown({}, {"token": "ghi"}) == "ghi"
    assert not open_.allows("tttttttttttttttttttté")
    assert len(Access.from_env(env={}).token) >= 16
    assert Access.from_env(env={"CONEQSA_CONSOLE_TOKEN": "s" * 16}).token == "s" * 16
    with pytest.raises(ValidationError, match="CONEQSA_CONSOLE_TOKEN: token: at least 16"):
        Access.from_env(env={"CONEQSA_CONSOLE_TOKEN": "short"})


def test_an_answer_carries_the_evidence_it_was_read_from():
    parsed = QuestionParsed(t=0, qid="q-1", urgency=0.2, scope="global", kind="attribute", targets=("sofa",),
                            object="sofa")
    snap = EvidenceSnapshot(qid="q-1", memory_version=3, tracks=(
        TrackView(track_id=1, label="sofa", confidence=0.8, position=(1, 2, 0), room="living room", n_views=3,
                  attributes={"color": ("red", 0.75)}),
        TrackView(track_id=2, label="chair", confidence=0.9, position=(1, 2, 0), room="kitchen", n_views=1)),
        views_per_room={"living room": 4})
    lines = evidence_lines(parsed, snap)
    assert lines == ("saw a sofa in the living room: confidence 0.80 over 3 views, color red (75%)",)
    none_seen = evidence_lines(parsed, snap.model_copy(update={"tracks": ()}))
    assert none_seen == ("no sofa in memory; looked at: living room (4 views)",)
    notes = EventNotes()
    assert notes.observe(parsed) == {}
    assert notes.observe(EvidenceProvided(t=0, to="answering", purpose="answer:q-1", snapshots=(snap,))) is None
    assert notes.observe(StepTaken(t=1, qid="q-1", step=1, pose=(0, 0, 0))) == {}
    got = notes.observe(Answered(t=2, qid="q-1", answer="A"))
    assert got == {"steps": 1, "evidence": lines}
    assert notes.observe(EvidenceProvided(t=0, to="stopping", purpose="stop:q-1", snapshots=(snap,))) is None
