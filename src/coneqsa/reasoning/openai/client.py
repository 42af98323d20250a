"""One OpenAI-compatible chat endpoint: a JSON-schema request, retries with backoff, errors of our own.

The ``openai`` client is imported lazily (``pip install 'coneqsa[openai]'``) and its own retries are
off: ``ChatClient.send`` sends exactly one request and translates every failure into a
``ModelTransportError`` (``retryable`` for 429, 5xx, timeouts and lost connections) or returns the raw
reply text. ``backoff_s`` gives the wait before a retry: the server's Retry-After when it sent one,
else exponential backoff with jitter drawn from a seeded generator. The API key is read from the
named environment variable when the client is built and is never logged, cached or put in an error.
"""

from __future__ import annotations

import os
import random
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from coneqsa.errors import BackendUnavailableError
from coneqsa.reasoning.openai.breaker import CircuitBreaker
from coneqsa.reasoning.openai.errors import ModelReplyError, ModelSetupError, ModelTransportError

__all__ = ["ChatClient", "Endpoint", "RawReply", "backoff_s"]


@dataclass(frozen=True, slots=True)
class Endpoint:
    """Where and how to call one model (the per-role settings of ``coneqsa.toml``)."""

    base_url: str
    model: str
    api_key_env: str | None = None
    temperature: float = 0.0
    timeout_s: float = 60.0
    max_retries: int = 3
    concurrency: int = 4


@dataclass(frozen=True, slots=True)
class RawReply:
    """The text of one successful reply, its token counts and how long the request took."""

    text: str
    prompt_tokens: int
    completion_tokens: int
    latency_s: float


def backoff_s(attempt: int, rng: random.Random, *, retry_after_s: float | None = None,
              base_s: float = 0.5, cap_s: float = 30.0) -> float:
    """The wait before retry number ``attempt`` (from 1): Retry-After when given (capped), else
    ``base_s * 2**(attempt-1)`` with full jitter in [50%, 100%] of it."""
    if retry_after_s is not None:
        return min(max(retry_after_s, 0.0), cap_s)
    full = min(base_s * 2 ** (attempt - 1), cap_s)
    return full * (0.5 + 0.5 * rng.random())


def _openai() -> Any:
    try:
        import openai
    except ImportError as exc:
        raise BackendUnavailableError("OpenAI-compatible", "openai", str(exc)) from None
    return openai


def _retry_after(headers: Mapping[str, str] | None) -> float | None:
    if not headers:
        return None
    raw = headers.get("retry-after")
    try:
        return float(raw) if raw is not None else None
    except ValueError:
        return None


class ChatClient:
    """Sends chat completion requests to one endpoint (thread-safe: the openai client is). ``breaker``
    is the circuit breaker of its server (shared by the clients of one ``base_url``; default: its own)."""

    def __init__(self, endpoint: Endpoint, *, environ: Mapping[str, str] | None = None,
                 breaker: CircuitBreaker | None = None) -> None:
        self.endpoint = endpoint
        self.breaker = breaker if breaker is not None else CircuitBreaker()
        env = os.environ if environ is None else environ
        key = "no-key"
        if endpoint.api_key_env:
            value = env.get(endpoint.api_key_env)
            if not value:
                raise ModelSetupError(f"the environment variable {endpoint.api_key_env} (api_key_env of model "
                                      f"{endpoint.model!r}) is not set", "no-key")
            key = value
        self._slots = threading.BoundedSemaphore(endpoint.concurrency)
        self._openai = _openai()
        self._client = self._openai.OpenAI(base_url=endpoint.base_url, api_key=key, timeout=endpoint.timeout_s,
                                           max_retries=0)

    def send(self, messages: Sequence[dict], schema_name: str, schema: dict) -> RawReply:
        """One request; the reply's text, or a ``ModelTransportError`` / ``ModelReplyError``."""
        with self._slots:  # at most ``concurrency`` requests in flight to this endpoint
            return self._send(messages, schema_name, schema)

    def _send(self, messages: Sequence[dict], schema_name: str, schema: dict) -> RawReply:
        oa = self._openai
        t0 = time.perf_counter()
        try:
            resp = self._client.chat.completions.create(
                model=self.endpoint.model, messages=list(messages), temperature=self.endpoint.temperature,
                response_format={"type": "json_schema",
                                 "json_schema": {"name": schema_name, "strict": True, "schema": schema}})
        except oa.APITimeoutError:
            raise ModelTransportError(f"{self.endpoint.model}: no reply within {self.endpoint.timeout_s} s",
                                      "timeout", retryable=True) from None
        except oa.APIConnectionError:
            raise ModelTransportError(f"{self.endpoint.model}: cannot connect to {self.endpoint.base_url}",
                                      "connection", retryable=True) from None
        except oa.APIStatusError as exc:
            code = exc.status_code
            raise ModelTransportError(f"{self.endpoint.model}: HTTP {code} from {self.endpoint.base_url}", str(code),
                                      retryable=code == 429 or code >= 500,
                                      retry_after_s=_retry_after(exc.response.headers)) from None
        except oa.APIResponseValidationError:
            raise ModelReplyError(f"{self.endpoint.model}: the response is not a chat completion", "malformed") \
                from None
        latency = time.perf_counter() - t0
        choices = getattr(resp, "choices", None)
        text = choices[0].message.content if choices else None
        if not isinstance(text, str):
            raise ModelReplyError(f"{self.endpoint.model}: the reply has no text content", "malformed")
        usage = getattr(resp, "usage", None)
        return RawReply(text, int(getattr(usage, "prompt_tokens", 0) or 0),
                        int(getattr(usage, "completion_tokens", 0) or 0), latency)
