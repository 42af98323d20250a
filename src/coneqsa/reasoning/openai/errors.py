"""The OpenAI-compatible backend's errors, translated at the boundary from the ``openai`` client's own::

    ConEQsAError
    └── ModelError              a model-backed role could not get a usable reply
        ├── ModelTransportError  429, 5xx, a timeout or no connection (``retryable``), or another HTTP status
        ├── ModelReplyError      a reply that is not JSON, breaks the schema or names no valid option
        └── ModelSetupError      the endpoint cannot be used as configured (a key variable that is unset)

``fault`` is the short name the episode log records ("429", "500", "timeout", "malformed", ...).
Messages never carry an API key: only the name of the variable that holds it.
"""

from __future__ import annotations

from coneqsa.errors import ConEQsAError

__all__ = ["ModelError", "ModelReplyError", "ModelSetupError", "ModelTransportError"]


class ModelError(ConEQsAError):
    """A model-backed role could not get a usable reply; ``fault`` names what went wrong."""

    def __init__(self, message: str, fault: str) -> None:
        super().__init__(message)
        self.fault = fault


class ModelTransportError(ModelError):
    """The request failed on the way; ``retry_after_s`` is the server's Retry-After, when it sent one."""

    def __init__(self, message: str, fault: str, *, retryable: bool, retry_after_s: float | None = None) -> None:
        super().__init__(message, fault)
        self.retryable = retryable
        self.retry_after_s = retry_after_s

    @property
    def rate_limited(self) -> bool:
        """An HTTP 429 that said when to come back: the server is alive and asks for a wait."""
        return self.fault == "429" and self.retry_after_s is not None


class ModelReplyError(ModelError):
    """A reply arrived but cannot be used: not JSON ("malformed"), off the schema ("off-schema"), or
    naming an answer that is not one of the question's options ("invalid-option")."""


class ModelSetupError(ModelError):
    """The endpoint is unusable as configured, before any request is sent."""
