"""The wire protocol: every message kind round-trips through the codec; bad messages name their field."""

from __future__ import annotations

import json

import numpy as np
import pytest

from coneqsa.dataset.generator import generate_dataset
from coneqsa.errors import MessageError
from coneqsa.methods import method, resolve
from coneqsa.protocol import (
    MESSAGE_TYPES,
    Answered,
    ArrayDigests,
    MemoryBlobStore,
    Message,
    decode,
    encode,
    get_array,
    parse_event,
    put_array,
)
from coneqsa.runtime.embedded import Toolkit, run_scenario
from coneqsa.runtime.kernel import Kernel


def _all_messages() -> list[Message]:
    """Every message of real episodes (shared and per-question memory; one with a preemption)."""
    seen: list[Message] = []
    original = Kernel.__init__

    def init(self, *a, **kw):
        kw["on_message"] = seen.append
        original(self, *a, **kw)

    kit = Toolkit()
    scenarios = generate_dataset("test", 40, 0).scenarios
    Kernel.__init__ = init  # type: ignore[method-assign]
    try:
        run_scenario(scenarios[0], method("explore-eqa"), toolkit=kit)
        rare = {"preempted", "directly_answered"}  # each in a few of the 40 episodes
        for sc in scenarios:  # until both have occurred
            r = run_scenario(sc, method("coneqsa"), toolkit=kit)
            rare -= {e.type for e in r.events}
            if not rare:
                break
        team = {"team_started", "allocated", "released"}  # a team's (issue 21)
        for sc in scenarios:
            r = run_scenario(sc, resolve("coneqsa").with_robots(3), toolkit=kit)
            team -= {e.type for e in r.events}
            if not team:
                break
    finally:
        Kernel.__init__ = original  # type: ignore[method-assign]
    return seen


@pytest.fixture(scope="module")
def messages() -> list[Message]:
    return _all_messages()


def test_every_message_kind_occurs_in_real_episodes(messages):
    # model_call and prechecked are sent only when reasoning roles run on a model (tests/test_reasoning_openai.py)
    assert {m.type for m in messages} == set(MESSAGE_TYPES) - {"model_call", "prechecked"}


def test_every_message_round_trips_exactly(messages):
    for m in messages:
        data = encode(m)
        back = decode(data)
        assert type(back) is type(m) and back == m and encode(back) == data


@pytest.mark.slow
def test_ids_are_deterministic_and_name_their_cause(messages):
    again = _all_messages()
    assert [m.id for m in again] == [m.id for m in messages]
    ids = {m.id for m in messages}
    assert all(m.id and m.episode and m.id.startswith(m.episode + "#") for m in messages)
    assert all(m.cause is None or m.cause in ids for m in messages)


def test_unknown_kind_and_bad_fields_name_the_field():
    with pytest.raises(MessageError) as err:
        decode(b'{"type": "teleported", "qid": "q1"}')
    assert [p.field for p in err.value.problems] == ["type"]
    good = json.loads(encode(Answered(qid="q1", answer="B", t=3.0)))
    for field, value in (("answer", "E"), ("t", -1.0), ("qid", 7)):
        bad = {**good, field: value}
        with pytest.raises(MessageError) as err:
            decode(json.dumps(bad))
        assert field in [p.field for p in err.value.problems]
    with pytest.raises(MessageError) as err:
        decode(json.dumps({**good, "smuggled": 1}))
    assert "smuggled" in [p.field for p in err.value.problems]
    with pytest.raises(MessageError, match="malformed"):
        decode(b"{not json")


def test_a_bus_message_is_not_an_episode_log_event():
    with pytest.raises(MessageError, match="not an episode-log event"):
        parse_event(b'{"type": "tick", "t": 0.0}')


def test_blobs_are_content_addressed_and_checked():
    store = MemoryBlobStore()
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    ref = put_array(store, a)
    assert put_array(store, a.copy()) == ref and len(store) == 1
    assert np.array_equal(get_array(store, ref), a) and get_array(store, ref).dtype == np.float32
    assert put_array(store, a.astype(np.float64)).sha256 != ref.sha256
    with pytest.raises(MessageError, match="blob not found"):
        get_array(MemoryBlobStore(), ref)


def test_array_digests_remember_only_arrays_that_cannot_change():
    digests = ArrayDigests(size=2)
    frozen = np.arange(12, dtype=np.float32).reshape(3, 4).copy()  # owns its data
    frozen.flags.writeable = False
    ref = put_array(MemoryBlobStore(), frozen, digests)
    other = MemoryBlobStore()  # a later episode's store: the remembered bytes go into it too
    assert put_array(other, frozen, digests) is ref and np.array_equal(get_array(other, ref), frozen)
    live = np.zeros(4, dtype=np.float32)
    put_array(MemoryBlobStore(), live, digests)
    live[0] = 1.0  # a writable array is hashed afresh every time
    assert put_array(MemoryBlobStore(), live, digests) == put_array(MemoryBlobStore(), live.copy())
    view = frozen[1:]  # read-only but not owning its data: not remembered either
    assert digests.get(view) is None and put_array(MemoryBlobStore(), view, digests) == put_array(
        MemoryBlobStore(), view.copy())
    for k in range(3):  # bounded: the oldest entry goes first
        more = np.full(2, k, dtype=np.int32)
        more.flags.writeable = False
        put_array(MemoryBlobStore(), more, digests)
    assert digests.get(frozen) is None


def test_non_finite_floats_round_trip_inside_nested_models_too():
    """Infinity and NaN survive the codec at any depth (pydantic would write a nested one as null)."""
    from coneqsa.protocol import MapPublished, MapSummary

    msg = MapPublished(t=1.0, summary=MapSummary(explored_m2=float("inf"), open_frontier_m2={"hall": float("inf")}))
    line = encode(msg)
    assert line.count(b"Infinity") == 2 and decode(line) == msg
