"""One OpenAI-compatible chat endpoint: a JSON-schema request, retries with backoff, errors of our own.

The ``openai`` client is imported lazily (``pip install 'coneqsa[openai]'``) and its own retries are
off: ``ChatClient.send`` sends exactly one request and translates every failure into a
``ModelTransportError`` (``retryable`` for 429, 5xx, timeouts and lost connections) or a
``ModelReplyError`` (a body that is not JSON, or JSON that is not a chat completion), or returns the raw
reply text: no exception of the ``openai`` client or of a JSON decoder leaves it. ``backoff_s`` is the
exponential backoff with jitter (drawn from a seeded generator) between retries; a 429 or 503 carries
the server's Retry-After. The API key is read from the named environment variable when the client
is built and is never logged, cached or put in an error.
"""

from __future__ import annotations

import json
import math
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
    max_retry_after_s: float = 5.0  # the most one call waits in all for a 429's Retry-After


@dataclass(frozen=True, slots=True)
class RawReply:
    """The text of one successful reply, its token counts and how long the request took."""

    text: str
    prompt_tokens: int
    completion_tokens: int
    latency_s: float


def backoff_s(attempt: int, rng: random.Random, *, base_s: float = 0.5, cap_s: float = 30.0) -> float:
    """The exponential backoff before retry number ``attempt`` (from 1): ``base_s * 2**(attempt-1)``,
    capped at ``cap_s``, with full jitter in [50%, 100%] of it (the caller weighs Retry-After against it)."""
    full = min(base_s * 2 ** (attempt - 1), cap_s)
    return full * (0.5 + 0.5 * rng.random())


def _openai() -> Any:
    try:
        import openai
    except ImportError as exc:
        raise BackendUnavailableError("OpenAI-compatible", "openai", str(exc)) from None
    return openai


def _retry_after(headers: Mapping[str, str] | None) -> float | None:
    """The wait in seconds a 429 or 503 asks for (``retry-after-ms``, else ``retry-after`` in seconds);
    None when absent or not a finite number >= 0 (an HTTP date is not read: it would need the wall clock)."""
    if not headers:
        return None
    for name, scale in (("retry-after-ms", 0.001), ("retry-after", 1.0)):
        raw = headers.get(name)
        try:
            value = float(raw) * scale if raw is not None else None
        except ValueError:
            value = None
        if value is not None and math.isfinite(value) and value >= 0:
            return value
    return None


def _reply_text(resp: Any) -> str:
    """The text of the first choice of a chat completion, or ``ModelReplyError`` ("malformed") when the
    server's JSON is not one (the client does not validate it: any shape may arrive)."""
    try:
        text = resp.choices[0].message.content
    except (AttributeError, IndexError, KeyError, TypeError):
        text = None
    if not isinstance(text, str):
        raise ModelReplyError("the reply is not a chat completion with text content", "malformed")
    return text


def _tokens(usage: Any, name: str) -> int:
    """A usage count, 0 when the server left it out or sent something that is not a count."""
    value = getattr(usage, name, 0)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value) or value < 0:
        return 0
    return int(value)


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
        except (json.JSONDecodeError, UnicodeDecodeError, RecursionError):  # the body, decoded by the client
            raise ModelReplyError(f"{self.endpoint.model}: the response body from {self.endpoint.base_url} is not "
                                  "JSON", "malformed") from None
        except oa.OpenAIError as exc:  # any other failure of the client: ours, named, not retried
            raise ModelTransportError(f"{self.endpoint.model}: {type(exc).__name__} from {self.endpoint.base_url}",
                                      "client-error", retryable=False) from None
        latency = time.perf_counter() - t0
        try:
            text = _reply_text(resp)
        except ModelReplyError as exc:
            raise ModelReplyError(f"{self.endpoint.model}: {exc}", exc.fault) from None
        usage = getattr(resp, "usage", None)
        return RawReply(text, _tokens(usage, "prompt_tokens"), _tokens(usage, "completion_tokens"), latency)
