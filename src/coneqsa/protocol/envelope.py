"""The envelope every message carries, and the phases that order messages of one moment (docs/design.md §3).

A message is a frozen pydantic model. Its envelope says which episode it belongs to, its deterministic
id (``<episode>#<sequence>``, never random), the simulated time ``t`` it happens at, the id of the
message whose handling emitted it (``cause``), and the schema version ``v``. Handlers create messages
with their payload and ``t`` only; the kernel stamps the rest when it accepts them.
"""

from __future__ import annotations

from enum import IntEnum
from typing import ClassVar

from pydantic import BaseModel, ConfigDict, Field

__all__ = ["SCHEMA_VERSION", "WIRE_CONFIG", "Message", "Phase"]

#: Version 2: the first version of the unified protocol (version 1 was the pre-protocol episode log).
SCHEMA_VERSION = 2


class Phase(IntEnum):
    """What happens first among messages of the same time (smaller first).

    START: the scenario begins. ARRIVE: questions arriving now (the evaluator's log; a question
    arriving as a step ends was heard during it). OBSERVE: a step's observation and everything it
    causes (memory, map, stop check). RECHECK: the Finishing Module's re-check after memory changed.
    LATE_INTAKE: questions heard while the agent was moving, taken in once the step is over. INTAKE:
    questions arriving while the agent stands. SELECT: the Planner chooses and steps. END: the
    episode closes once nothing else is due.
    """

    START = 0
    ARRIVE = 1
    OBSERVE = 2
    RECHECK = 3
    LATE_INTAKE = 4
    INTAKE = 5
    SELECT = 6
    END = 9


#: Every protocol model's settings: frozen, no unknown fields, and Infinity/NaN written as JSON's common
#: extension (as ``json.dumps`` writes them) wherever a float sits, nested models included.
WIRE_CONFIG = ConfigDict(frozen=True, extra="forbid", ser_json_inf_nan="constants")


class Message(BaseModel):
    """The envelope; subclasses add ``type`` (the discriminator) and their payload.

    ``PHASE`` is the phase a message of this type always has; None means it inherits the phase of the
    message that caused it, so that consequences are handled within the moment's phase, depth first.
    ``LOGGED`` says whether the episode log records it.
    """

    model_config = WIRE_CONFIG

    PHASE: ClassVar[Phase | None] = None
    LOGGED: ClassVar[bool] = False

    type: str
    v: int = SCHEMA_VERSION
    id: str = ""
    episode: str = ""
    t: float = Field(default=0.0, ge=0.0)
    cause: str | None = None
