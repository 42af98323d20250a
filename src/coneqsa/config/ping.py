"""One tiny chat request per distinct OpenAI-compatible endpoint of a config, to find a wrong URL,
model name or key before a long run does. The ``openai`` client is imported only here."""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from dataclasses import dataclass

from coneqsa.config.models import ConeqsaConfig
from coneqsa.errors import BackendUnavailableError

__all__ = ["PingResult", "ping_endpoints"]

#: The key sent to servers that take none (vLLM and Ollama accept any value).
_NO_KEY = "EMPTY"
_MAX_DETAIL = 160


@dataclass(frozen=True, slots=True)
class PingResult:
    """The outcome for one endpoint; ``detail`` never contains the API key."""

    base_url: str
    model: str
    roles: tuple[str, ...]
    ok: bool
    detail: str
    latency_ms: float


def _scrub(text: str, secret: str) -> str:
    text = " ".join(text.split())
    if secret and secret != _NO_KEY:
        text = text.replace(secret, "***")
    return text[:_MAX_DETAIL]


def ping_endpoints(config: ConeqsaConfig, *, environ: Mapping[str, str] | None = None) -> list[PingResult]:
    """Ask each endpoint for a one-token completion, without retries, under its role's timeout."""
    try:
        import openai
    except ImportError as exc:
        raise BackendUnavailableError("openai", "openai", str(exc)) from None
    env = os.environ if environ is None else environ
    results = []
    for (url, model, key_env), roles in config.endpoints().items():
        role = config.role(roles[0])
        key = env.get(key_env, "") if key_env else _NO_KEY
        client = openai.OpenAI(base_url=url, api_key=key or _NO_KEY, timeout=role.timeout_s, max_retries=0)
        t0 = time.perf_counter()
        ok = False
        try:
            reply = client.chat.completions.create(
                model=model, messages=[{"role": "user", "content": "Reply with the word OK."}],
                max_tokens=1, temperature=0.0,
            )
            if getattr(reply, "choices", None):
                ok, detail = True, f"answered as {getattr(reply, 'model', None) or model}"
            else:
                detail = "the reply is not a chat completion"
        except (ValueError, RecursionError):  # the client decoding a body that is not JSON
            detail = "the reply is not JSON"
        except openai.APIStatusError as exc:
            detail = f"HTTP {exc.status_code}: {exc.message}"
        except openai.APITimeoutError:
            detail = f"timed out after {role.timeout_s:g} s"
        except openai.APIConnectionError as exc:
            detail = f"cannot connect ({exc.__cause__ or exc})"
        except openai.OpenAIError as exc:
            detail = f"{type(exc).__name__}: {exc}"
        finally:
            client.close()
        latency = (time.perf_counter() - t0) * 1000.0
        results.append(PingResult(url, model, tuple(roles), ok, _scrub(detail, key), latency))
    return results
