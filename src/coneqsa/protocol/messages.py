"""Every message of the pipeline (docs/design.md §4): the episode log's events and the modules' messages.

One type system for both. Messages marked ``LOGGED`` are the episode log: every metric is computed
from them alone, so a log from any runtime can be scored. The others travel between modules only.
``scenario_started`` and ``question_arrived`` are the Generator's and carry the annotations the
evaluator needs (true answer, annotated urgency); no agent module subscribes to them.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import BaseModel, Field

from coneqsa.protocol.blobs import BlobRef
from coneqsa.protocol.envelope import WIRE_CONFIG, Message, Phase
from coneqsa.protocol.evidence import EvidenceSnapshot, MapSummary, QuestionView
from coneqsa.protocol.room_grid import RoomGrid

__all__ = [
    "Allocated", "AnswerRequested", "Answered", "Assignment", "DetectionView", "DirectlyAnswered", "Enqueued",
    "EpisodeClosing",
    "EpisodeDrained", "EpisodeStart", "EvidenceProvided", "EvidenceRequested", "IntakeReleased",
    "MapPublished", "MemoryChanged", "MemoryReset", "ModelCall", "MoveCommand", "Moving", "NotSettled", "Observed",
    "PoolEntry", "PoolUpdated", "PrecheckItem", "Prechecked", "Preempted", "QuestionArrived", "QuestionAsked",
    "QuestionDeferred", "QuestionParsed", "RecordView", "Released", "ScenarioFinished", "ScenarioStarted", "Selected",
    "SettleRequested", "StepTaken", "StopChecked", "StopRequested", "TeamStarted", "Tick", "body_name",
]

Letter = Literal["A", "B", "C", "D"]
Pose3 = tuple[float, float, float]


def _first_robot(robot: int) -> bool:
    return robot == 0


#: A robot's index in its team (0: the first, the only one of a single agent). Robot 0 is left out of a
#: log line, so that a single agent's log is the one it always was.
Robot = Annotated[int, Field(ge=0, exclude_if=_first_robot)]


def body_name(robot: int) -> str:
    """The module name of robot ``robot``'s body: ``body`` for the first (a single agent's), ``body1``, ..."""
    return "body" if robot == 0 else f"body{robot}"


class _Logged(Message):
    LOGGED: ClassVar[bool] = True


# --------------------------------------------------------------------------------- the episode log
class ScenarioStarted(_Logged):
    PHASE: ClassVar[Phase | None] = Phase.START
    type: Literal["scenario_started"] = "scenario_started"
    scenario: str
    method: str
    max_steps: int = Field(gt=0)
    step_seconds: float = Field(gt=0.0)
    n_questions: int = Field(ge=0)
    scenario_digest: str = ""


class QuestionArrived(_Logged):
    """Written by the Generator; ``answer``, ``urgency`` and ``category`` are the annotations."""

    PHASE: ClassVar[Phase | None] = Phase.ARRIVE
    type: Literal["question_arrived"] = "question_arrived"
    qid: str
    text: str
    choices: tuple[str, ...]
    answer: str
    urgency: float = Field(ge=0.0, le=1.0)
    category: str
    max_steps: int = Field(gt=0)


class QuestionParsed(_Logged):
    """The Parser's reading of a question (never the annotation) and the questions it depends on."""

    type: Literal["question_parsed"] = "question_parsed"
    qid: str
    text: str = ""
    choices: tuple[str, ...] = ()
    urgency: float = Field(ge=0.0, le=1.0, description="the Parser's estimate, not the annotation")
    scope: Literal["local", "global"]
    kind: str
    targets: tuple[str, ...] = ()
    object: str | None = None
    room: str | None = None
    room_type: str | None = None
    landmark: str | None = None
    attribute: str | None = None
    relation: str | None = None
    asks: Literal["subject", "reference"] | None = None
    depends_on: tuple[str, ...] = ()
    grounded: bool = True  # False: the question names nothing the agent can look for (old logs: True)

    def view(self) -> QuestionView:
        return QuestionView(qid=self.qid, text=self.text, choices=self.choices, kind=self.kind,
                            targets=self.targets, object=self.object, room=self.room, room_type=self.room_type,
                            landmark=self.landmark, attribute=self.attribute, relation=self.relation,
                            scope=self.scope, urgency=self.urgency, asks=self.asks)


class DirectlyAnswered(_Logged):
    """The Finishing Module found the answer in Group Memory before any step for this question."""

    type: Literal["directly_answered"] = "directly_answered"
    qid: str
    confidence: float


class Enqueued(_Logged):
    """The Question Pool took the question; ``depends_on`` are the open prerequisites it waits for."""

    type: Literal["enqueued"] = "enqueued"
    qid: str
    priority: float
    status: Literal["ready", "pending"]
    depends_on: tuple[str, ...] = ()


class Selected(_Logged):
    """The Planner starts (or resumes) exploring for ``qid``; ``priorities`` is the pool at that moment."""

    type: Literal["selected"] = "selected"
    qid: str
    priorities: dict[str, float] = Field(default_factory=dict)
    robot: Robot = 0


class Preempted(_Logged):
    """Robot ``robot`` stops exploring for ``qid`` to serve ``by``."""

    type: Literal["preempted"] = "preempted"
    qid: str
    by: str
    robot: Robot = 0


class StepTaken(_Logged):
    """One exploration step for ``qid`` ended at ``t`` with the agent (robot ``robot`` of a team) at ``pose``.

    ``frontiers`` are the centroids of the frontiers on the agent's own map after the step (for
    figures; no metric reads them).
    """

    type: Literal["step_taken"] = "step_taken"
    qid: str
    step: int = Field(ge=1, description="index of this step in the scenario, from 1")
    pose: Pose3
    target: tuple[float, float] | None = None
    frontiers: tuple[tuple[float, float], ...] = ()
    robot: Robot = 0


class StopChecked(_Logged):
    type: Literal["stop_checked"] = "stop_checked"
    qid: str
    confidence: float
    stop: bool
    reason: str = ""  # why it stopped ("" in old logs and when it did not)


class Answered(_Logged):
    """The final answer to ``qid``; exactly one per question in a complete log."""

    type: Literal["answered"] = "answered"
    qid: str
    answer: Letter
    confidence: float = 0.0
    direct: bool = False
    budget_spent: bool = False


class ScenarioFinished(_Logged):
    """The end of a scenario; ``objects`` are the agent's remembered objects as (label, x, y, confidence)."""

    type: Literal["scenario_finished"] = "scenario_finished"
    scenario: str
    steps: int = Field(ge=0)
    objects: tuple[tuple[str, float, float, float], ...] = ()


class TeamStarted(_Logged):
    """A team of several robots begins (never logged for a single agent): each robot's start pose, whether
    the scenario listed them (``init_poses``) or they were derived from the seed and the free space, and
    the allocation policy that assigns questions to robots."""

    PHASE: ClassVar[Phase | None] = Phase.START
    type: Literal["team_started"] = "team_started"
    robots: tuple[Pose3, ...] = Field(min_length=2)
    source: Literal["init_poses", "derived"]
    allocation: str


class Assignment(BaseModel):
    """One robot's part in an allocation: the question it serves (None: none is open for it) and why."""

    model_config = WIRE_CONFIG
    robot: int = Field(ge=0)
    qid: str | None = None
    reason: str = ""


class Allocated(_Logged):
    """The Planner's allocation of questions to the robots standing at this moment (a team only), logged
    whenever it changes what a robot serves; ``assignments`` holds every robot it decided for."""

    type: Literal["allocated"] = "allocated"
    policy: str
    assignments: tuple[Assignment, ...]


class Released(_Logged):
    """Robot ``robot`` stops serving ``qid`` without taking another question (a team only): nothing is
    left for it to explore there that another robot is not exploring, or the question's budget is taken."""

    type: Literal["released"] = "released"
    qid: str
    robot: int = Field(ge=0)
    reason: str = ""


class ModelCall(_Logged):
    """One call of a model-backed reasoning role (written only when a role runs on a model, never for
    the symbolic default). ``latency_s`` and the tokens are those of the request that produced the
    reply, also when the reply was replayed from the cache, so a replayed log equals the recorded one.
    ``attempts`` likewise. ``faults`` lists what went wrong on the way ("429", "500", "timeout",
    "malformed", "off-schema", "invalid-option", ...); ``fallback`` says why the symbolic reasoner
    answered instead, or is None."""

    type: Literal["model_call"] = "model_call"
    role: str
    model: str
    prompt_version: int = Field(ge=0)
    key: str = Field(description="digest of the request content (the cache key)")
    items: int = Field(ge=0, description="questions or frontiers carried by the one request")
    attempts: int = Field(ge=0, description="HTTP requests the reply took, retries included")
    prompt_tokens: int = Field(default=0, ge=0)
    completion_tokens: int = Field(default=0, ge=0)
    latency_s: float = Field(default=0.0, ge=0.0)
    faults: tuple[str, ...] = ()
    fallback: str | None = None


# ---------------------------------------------------------------------------------- between modules
class EpisodeStart(Message):
    """The kernel to every module: the episode begins; what the agent may know of the scenario."""

    PHASE: ClassVar[Phase | None] = Phase.START
    type: Literal["episode_start"] = "episode_start"
    scenario: str
    max_steps: int = Field(gt=0)


class QuestionAsked(Message):
    """Generator -> Parser: a question reached the agent (text and choices only)."""

    PHASE: ClassVar[Phase | None] = Phase.INTAKE
    type: Literal["question_asked"] = "question_asked"
    qid: str
    text: str
    choices: tuple[str, ...]
    user: str | None = None


class IntakeReleased(Message):
    """Parser -> itself: the step is over; parse the questions heard during it."""

    PHASE: ClassVar[Phase | None] = Phase.LATE_INTAKE
    type: Literal["intake_released"] = "intake_released"


class QuestionDeferred(Message):
    """Finishing Module -> Question Pool: memory cannot answer yet; explore for it."""

    type: Literal["question_deferred"] = "question_deferred"
    qid: str


class PoolEntry(BaseModel):
    model_config = WIRE_CONFIG
    qid: str
    priority: float
    status: Literal["ready", "pending"]
    arrival_t: float


class PoolUpdated(Message):
    """Question Pool -> Planner: every active question, best first, after any change.

    ``gate``: only ready questions may be selected. ``fifo``: the pool orders by arrival and never
    asks for preemption.
    """

    type: Literal["pool_updated"] = "pool_updated"
    entries: tuple[PoolEntry, ...] = ()
    gate: bool = True
    fifo: bool = False


class SettleRequested(Message):
    """Planner -> Finishing Module: a selected question; answer it from memory if memory settles it."""

    type: Literal["settle_requested"] = "settle_requested"
    qid: str
    used_steps: int = Field(ge=0)


class NotSettled(Message):
    """Finishing Module -> Planner: memory does not settle ``qid``; explore for it."""

    type: Literal["not_settled"] = "not_settled"
    qid: str


class EvidenceRequested(Message):
    """A module -> Group Memory: snapshots for these questions (one reply, in the same order)."""

    type: Literal["evidence_requested"] = "evidence_requested"
    requester: str
    purpose: str
    questions: tuple[QuestionView, ...]


class EvidenceProvided(Message):
    """Group Memory -> the requester named in ``to``: one snapshot per requested question."""

    type: Literal["evidence_provided"] = "evidence_provided"
    to: str
    purpose: str
    snapshots: tuple[EvidenceSnapshot, ...]


class MapPublished(Message):
    """Planner -> Group Memory: the map summary after a step, for the snapshots that follow, and the map's
    labelled room segments (``rooms``), by which Group Memory places the objects it remembers."""

    type: Literal["map_published"] = "map_published"
    summary: MapSummary
    rooms: RoomGrid | None = None


class MoveCommand(Message):
    """Planner -> the body named ``to`` (one per robot: ``body_name``): step towards ``target`` (x, y, yaw)
    for ``qid``."""

    type: Literal["move_command"] = "move_command"
    to: str = "body"
    qid: str
    target: Pose3
    reason: str


class Moving(Message):
    """Body -> everyone: the agent is moving until ``until`` (questions heard meanwhile wait for the stop)."""

    type: Literal["moving"] = "moving"
    until: float
    robot: Robot = 0


class DetectionView(BaseModel):
    model_config = WIRE_CONFIG
    label: str
    confidence: float
    position: Pose3
    box: tuple[int, int, int, int]
    attributes: dict[str, str] = {}
    distance_m: float = 0.0


class RecordView(BaseModel):
    """The semantic record of one observation (the paper's a-hat) as it travels."""

    model_config = WIRE_CONFIG
    step: int
    pose: Pose3
    room: str
    caption: str
    detections: tuple[DetectionView, ...] = ()


class Observed(Message):
    """Body -> Group Memory and Planner: one observation, annotated; arrays as blob references."""

    PHASE: ClassVar[Phase | None] = Phase.OBSERVE
    type: Literal["observed"] = "observed"
    step: int = Field(ge=0)
    pose: Pose3
    record: RecordView
    depth: BlobRef
    intrinsics: dict[str, float]
    rgb: BlobRef | None = None
    robot: Robot = 0


class MemoryChanged(Message):
    """Group Memory -> Finishing Module: memory was written; waiting questions may be settled now."""

    PHASE: ClassVar[Phase | None] = Phase.RECHECK
    type: Literal["memory_changed"] = "memory_changed"
    version: int


class MemoryReset(Message):
    """Planner -> Group Memory: a question starts with empty memory (keep only the latest view)."""

    type: Literal["memory_reset"] = "memory_reset"
    qid: str


class StopRequested(Message):
    """Planner -> Stopping Module: decide after a step (or when nothing is left to explore)."""

    type: Literal["stop_requested"] = "stop_requested"
    qid: str
    used_steps: int = Field(ge=0)
    max_steps: int = Field(gt=0)
    exhausted: bool = False
    reason: str = ""  # with ``exhausted``: why nothing is left to explore


class AnswerRequested(Message):
    """Finishing or Stopping Module -> Answering Module. With a model-backed sender, ``letter`` is its own
    assessment on the snapshot of ``memory_version`` by the model ``assessed_by``: an Answering Module on
    the same model that gets the same snapshot answers with it instead of asking again."""

    type: Literal["answer_requested"] = "answer_requested"
    qid: str
    confidence: float
    used_steps: int = Field(ge=0)
    budget_spent: bool = False
    letter: Letter | None = None
    memory_version: int | None = None
    assessed_by: str = ""


class PrecheckItem(BaseModel):
    model_config = WIRE_CONFIG
    qid: str
    snapshot: str = Field(description="digest of the evidence snapshot the assessment was made on")
    letter: Letter
    confidence: float
    reason: str


class Prechecked(Message):
    """Stopping Module -> Finishing Module: the waiting questions assessed for the Finishing Module in the
    stop check's request, by the model ``assessed_by``; its re-check of the same snapshots uses them."""

    type: Literal["prechecked"] = "prechecked"
    assessed_by: str
    items: tuple[PrecheckItem, ...]


class Tick(Message):
    """Planner -> itself: choose what to do at this moment, after everything else of the moment."""

    PHASE: ClassVar[Phase | None] = Phase.SELECT
    type: Literal["tick"] = "tick"


class EpisodeDrained(Message):
    """The kernel -> Planner: nothing else is due; close the episode."""

    PHASE: ClassVar[Phase | None] = Phase.END
    type: Literal["episode_drained"] = "episode_drained"


class EpisodeClosing(Message):
    """Planner -> Group Memory: the episode ends after ``steps`` steps; report what is remembered."""

    type: Literal["episode_closing"] = "episode_closing"
    scenario: str
    steps: int = Field(ge=0)
