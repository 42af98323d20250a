"""Fan-out delivery and the wire form of lockstep, without a Redis server.

The kernel hands a message to all its subscribers in one ``deliver_all`` call when the transport has
one; the log must be the in-process kernel's, byte for byte. The wire form must decode to the very
message it encodes, non-finite floats included; raw XREAD replies must read the same in RESP2 and RESP3.
"""

from __future__ import annotations

import pytest

from coneqsa.dataset.generator import generate_dataset
from coneqsa.errors import MessageError
from coneqsa.protocol.codec import decode, to_line
from coneqsa.protocol.messages import EpisodeStart, QuestionAsked, Tick
from coneqsa.runtime.embedded import Toolkit, build_modules, episode
from coneqsa.runtime.kernel import InProcessTransport, Kernel
from coneqsa.runtime.redis._wire import decode_outbox, entries, outbox_json, wire


class FanOut:
    """In-process modules behind ``deliver_all``; records how many subscribers each call covered."""

    def __init__(self, modules) -> None:
        self.inner = InProcessTransport({m.name: m for m in modules})
        self.widths: list[int] = []

    def deliver(self, module, msg):  # pragma: no cover - the kernel must not use it
        raise AssertionError("a fan-out transport's deliver was called")

    def deliver_all(self, modules, msg):
        self.widths.append(len(modules))
        return [self.inner.deliver(m, msg) for m in modules]


def _modules(sc, name: str, kit: Toolkit):
    return build_modules(episode(sc, name, kit))


@pytest.mark.parametrize("name", ["coneqsa", "explore-eqa"])
def test_fan_out_delivery_gives_the_in_process_log_byte_for_byte(name):
    sc = generate_dataset("test", 2, 0).scenarios[1]
    kit = Toolkit()
    first = EpisodeStart(scenario=sc.id, max_steps=sc.max_steps)
    mods = _modules(sc, name, kit)
    plain = Kernel.in_process("e", mods).run(first)
    mods = _modules(sc, name, kit)
    fan = FanOut(mods)
    fanned = Kernel("e", [(m.name, m.subscribes) for m in mods], fan).run(first)
    assert [to_line(e) for e in fanned] == [to_line(e) for e in plain]
    assert max(fan.widths) >= 3  # observed goes to memory, pool and planner in one call


def test_the_wire_form_decodes_to_the_same_message_even_with_non_finite_floats():
    for t in (0.0, 1e-7, 0.1 + 0.2, 1e300, float("inf")):
        msg = Tick(t=t, id="e#1", episode="e")
        assert decode(wire(msg)) == msg
    q = QuestionAsked(t=3.0, qid="q", text="Où est la cuisinière ? ✓", choices=("Oui", "Non"))
    assert decode(wire(q)) == q
    assert decode_outbox(outbox_json([q, Tick(t=2.5)]), "x") == [q, Tick(t=2.5)]
    assert decode_outbox(outbox_json([]), "x") == []


def test_a_bad_outbox_fails_with_our_error_naming_the_message_and_field():
    bad = outbox_json([Tick(t=1.0)]).replace(b'"t":1.0', b'"t":"soon"')
    with pytest.raises(MessageError) as err:
        decode_outbox(bad, "reply of planner")
    assert "reply of planner[0]" in str(err.value.problems[0]) and "t" in str(err.value.problems[0])


def test_raw_stream_replies_read_the_same_in_resp2_and_resp3():
    resp2 = [[b"s", [[b"1-0", [b"id", b"a", b"role", b"r"]], [b"2-0", [b"id", b"b", b"role", b"r"]]]]]
    resp3 = {b"s": [[b"1-0", [b"id", b"a", b"role", b"r"]], [b"2-0", [b"id", b"b", b"role", b"r"]]]}
    want = [(b"s", b"1-0", {b"id": b"a", b"role": b"r"}), (b"s", b"2-0", {b"id": b"b", b"role": b"r"})]
    assert entries(resp2) == want and entries(resp3) == want
    assert entries(None) == [] and entries([]) == []
