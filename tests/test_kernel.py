"""The kernel: same-time messages by phase then sequence, consequences depth first, drained at the end."""

from __future__ import annotations

from coneqsa.modules.base import Module, Outbox
from coneqsa.protocol import (
    EpisodeClosing,
    EpisodeDrained,
    EpisodeStart,
    EvidenceProvided,
    IntakeReleased,
    NotSettled,
    QuestionArrived,
    QuestionAsked,
    QuestionDeferred,
    Tick,
)
from coneqsa.runtime.kernel import InProcessTransport, Kernel, SimulatedClock


def _asked(qid: str, t: float) -> QuestionAsked:
    return QuestionAsked(t=t, qid=qid, text=qid, choices=("Yes", "No"))


def _arrived(qid: str, t: float) -> QuestionArrived:
    return QuestionArrived(t=t, qid=qid, text=qid, choices=("Yes", "No"), answer="A", urgency=0.5,
                           category="existence", max_steps=5)


class Source(Module):
    """Emits, at start and out of order, messages of several phases at the same time and later."""

    name = "source"
    subscribes = (EpisodeStart,)

    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        return [Tick(t=10.0), _asked("late", 20.0), _asked("b", 10.0), _arrived("b", 10.0),
                IntakeReleased(t=10.0), _asked("c", 10.0)]


class Recorder(Module):
    name = "recorder"
    subscribes = (Tick, QuestionAsked, IntakeReleased, QuestionArrived, QuestionDeferred, NotSettled, EpisodeDrained)

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[tuple[float, str, str]] = []

    def _note(self, msg, what: str = "") -> None:
        self.seen.append((msg.t, msg.type, what or getattr(msg, "qid", "")))

    def on_tick(self, msg: Tick) -> Outbox:
        self._note(msg)
        return []

    def on_question_arrived(self, msg: QuestionArrived) -> Outbox:
        self._note(msg)
        return []

    def on_intake_released(self, msg: IntakeReleased) -> Outbox:
        self._note(msg)
        return []

    def on_question_asked(self, msg: QuestionAsked) -> Outbox:
        self._note(msg)
        # Two consequences of the same moment and phase: both are handled before the next question.
        return [QuestionDeferred(t=msg.t, qid=msg.qid), NotSettled(t=msg.t, qid=msg.qid)]

    def on_question_deferred(self, msg: QuestionDeferred) -> Outbox:
        self._note(msg)
        return []

    def on_not_settled(self, msg: NotSettled) -> Outbox:
        self._note(msg)
        return []

    def on_episode_drained(self, msg: EpisodeDrained) -> Outbox:
        self._note(msg)
        return [EpisodeClosing(t=msg.t, scenario="s", steps=0)]


def test_same_time_messages_go_by_phase_then_sequence_and_consequences_depth_first():
    rec = Recorder()
    clock = SimulatedClock()
    kernel = Kernel.in_process("ep", [Source(), rec], clock=clock)
    kernel.run(EpisodeStart(scenario="s", max_steps=5))
    assert rec.seen == [
        (10.0, "question_arrived", "b"),        # ARRIVE
        (10.0, "intake_released", ""),          # LATE_INTAKE
        (10.0, "question_asked", "b"),          # INTAKE, in the order emitted ...
        (10.0, "question_deferred", "b"),       # ... each with its consequences first
        (10.0, "not_settled", "b"),
        (10.0, "question_asked", "c"),
        (10.0, "question_deferred", "c"),
        (10.0, "not_settled", "c"),
        (10.0, "tick", ""),                     # SELECT
        (20.0, "question_asked", "late"),
        (20.0, "question_deferred", "late"),
        (20.0, "not_settled", "late"),
        (20.0, "episode_drained", ""),          # END, once nothing else is due
    ]
    assert clock.now == 20.0
    assert [m.type for m in kernel.log] == ["question_arrived"]  # only LOGGED messages are the log


def test_messages_are_stamped_with_deterministic_ids_and_their_cause():
    seen = []
    kernel = Kernel.in_process("ep", [Source(), Recorder()], on_message=seen.append)
    kernel.run(EpisodeStart(scenario="s", max_steps=5))
    assert seen[0].id == "ep#0" and seen[0].cause is None
    by_id = {m.id: m for m in seen}
    deferred = next(m for m in seen if m.type == "question_deferred")
    assert by_id[deferred.cause].type == "question_asked"
    assert all(m.episode == "ep" for m in seen)
    again = []
    Kernel.in_process("ep", [Source(), Recorder()], on_message=again.append).run(
        EpisodeStart(scenario="s", max_steps=5))
    assert again == seen


def test_a_consequence_is_never_scheduled_before_its_cause():
    class Back(Module):
        name = "back"
        subscribes = (Tick,)

        def on_tick(self, msg: Tick) -> Outbox:
            return [QuestionDeferred(t=msg.t - 5.0, qid="x")] if msg.t == 10.0 else []

    times = []
    Kernel.in_process("ep", [Back(), Source()], on_message=lambda m: times.append(m.t)).run(
        EpisodeStart(scenario="s", max_steps=5))
    assert times == sorted(times)


class _Asker(Module):
    """Sends one addressed reply to each of two modules, and one to a module that is not there."""

    name = "asker"
    subscribes = (EpisodeStart,)

    def on_episode_start(self, msg: EpisodeStart) -> Outbox:
        return [EvidenceProvided(t=0.0, to=to, purpose="p", snapshots=()) for to in ("left", "right", "nobody")]


class _Listener(Module):
    subscribes = (EvidenceProvided,)

    def __init__(self, name: str) -> None:
        self.name = name  # type: ignore[misc]
        super().__init__()
        self.got: list[str] = []

    def on_evidence_provided(self, msg: EvidenceProvided) -> Outbox:
        self.got.append(msg.to)
        return []


class _CountingTransport(InProcessTransport):
    def __init__(self, modules) -> None:
        super().__init__(modules)
        self.calls: list[tuple[str, str]] = []

    def deliver(self, module: str, msg) -> list:
        self.calls.append((module, msg.type))
        return super().deliver(module, msg)


def test_an_addressed_message_goes_to_its_addressee_alone() -> None:
    left, right = _Listener("left"), _Listener("right")
    modules = [_Asker(), left, right]
    transport = _CountingTransport({m.name: m for m in modules})
    Kernel("ep", [(m.name, m.subscribes) for m in modules], transport).run(EpisodeStart(scenario="s", max_steps=5))
    assert left.got == ["left"] and right.got == ["right"]
    # The transport was asked once per addressee: no module saw a reply meant for another, and a reply
    # to a module that is not subscribed went nowhere.
    assert [c for c in transport.calls if c[1] == "evidence_provided"] == [("left", "evidence_provided"),
                                                                         ("right", "evidence_provided")]
