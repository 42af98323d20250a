"""The key layout of one deployment (docs/design.md §10): every key starts with the deployment's prefix.

Streams shared by the services of a deployment: one per message type, and the dead-letter stream.
Keys of one run (a bench invocation, say) live under ``<prefix>:run:<run>:``, so two runs on one
Redis never mix: episode configs, the handled-input log of each (episode, role), the reply streams.
Blobs are content-addressed and may be shared by runs.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from coneqsa.runtime.redis._errors import BrokerError

__all__ = ["Keys"]

_PREFIX = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")
_RUN = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


@dataclass(frozen=True, slots=True)
class Keys:
    prefix: str = "coneqsa"

    def __post_init__(self) -> None:
        if not _PREFIX.match(self.prefix):
            raise BrokerError(f"prefix: {self.prefix!r} must be 1-64 letters, digits, '_', '.' or '-'")

    @staticmethod
    def valid_run(run: str) -> bool:
        return bool(_RUN.match(run))

    def stream(self, kind: str, to: str | None = None) -> str:
        """The stream of one message type (``observed``, ``tick``, ...); a type addressed to one module
        (it has a ``to`` field) has one stream per addressee, ``<type>@<role>``."""
        return f"{self.prefix}:stream:{kind}" + (f"@{to}" if to else "")

    def kind_of(self, stream: str) -> tuple[str, str | None]:
        """(type, addressee or None) of a stream key."""
        kind, _, to = stream.rsplit(":", 1)[-1].partition("@")
        return kind, to or None

    def role_stream(self, kind: type, role: str) -> str:
        """The stream ``role`` reads for message class ``kind``."""
        name = kind.model_fields["type"].default
        return self.stream(name, role if "to" in kind.model_fields else None)

    @property
    def dead(self) -> str:
        return f"{self.prefix}:dead"

    @property
    def runs(self) -> str:
        return f"{self.prefix}:runs"

    def run(self, run: str) -> str:
        return f"{self.prefix}:run:{run}"

    def episode(self, run: str, episode: str) -> str:
        return f"{self.run(run)}:episode:{episode}"

    def log(self, run: str, episode: str, role: str) -> str:
        """The inputs ``role`` handled in ``episode``, in order: what a restarted service replays."""
        return f"{self.run(run)}:log:{episode}:{role}"

    def reply(self, run: str, episode: str) -> str:
        """Where services put their outboxes for a lockstep coordinator (one stream per episode)."""
        return f"{self.run(run)}:reply:{episode}"

    def calls(self, run: str, episode: str) -> str:
        """Model calls of the episode by kind (a hash the services HINCRBY in their commits)."""
        return f"{self.run(run)}:calls:{episode}"

    def blob(self, sha: str) -> str:
        return f"{self.prefix}:blob:{sha}"

    def live(self, name: str) -> str:
        """Live mode's keys: ``ask`` (questions in, group ``live``), ``events`` (out), ``qids`` (the question
        id counter), ``agent`` (the lease of the one live agent of the deployment)."""
        return f"{self.prefix}:live:{name}"
