"""Who may ask, and who may watch: one token, printed when the console starts or taken from the environment.

Asking always needs the token; watching needs it only when the console is ``private``. A request shows the
token in an ``Authorization: Bearer`` header or ``X-Coneqsa-Token`` (the page's form), or as ``?token=`` (an
``EventSource`` cannot set headers). The page's own link carries it after ``#``, which a browser never sends.
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Mapping
from dataclasses import dataclass

from coneqsa.errors import Problem, ValidationError

__all__ = ["ENV", "Access"]

#: The environment variable a token may come from (else one is made and printed).
ENV = "CONEQSA_CONSOLE_TOKEN"
_MIN_LEN = 16


@dataclass(frozen=True, slots=True)
class Access:
    """The console's token and whether watching needs it too."""

    token: str
    private: bool = False

    @classmethod
    def from_env(cls, private: bool = False, env: Mapping[str, str] = os.environ) -> Access:
        """The token of ``CONEQSA_CONSOLE_TOKEN`` (at least 16 characters, printable ASCII), else a new one."""
        token = env.get(ENV, "")
        if token and (len(token) < _MIN_LEN or not token.isascii() or not token.isprintable() or " " in token):
            raise ValidationError("console token refused", [Problem(ENV, "token", f"at least {_MIN_LEN} printable "
                                                                    "ASCII characters, no spaces")])
        return cls(token or secrets.token_urlsafe(24), private)

    def shown(self, headers: Mapping[str, str], query: Mapping[str, str]) -> str | None:
        """The token a request carries, if any."""
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            return auth[7:].strip()
        return headers.get("x-coneqsa-token") or query.get("token")

    def allows(self, shown: str | None) -> bool:
        return shown is not None and secrets.compare_digest(shown.encode("utf-8", "replace"), self.token.encode())

    def may_watch(self, shown: str | None) -> bool:
        return not self.private or self.allows(shown)
