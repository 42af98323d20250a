"""Connecting to Redis: the one place redis-py is imported (lazily) and its errors are translated.

``connect(url)`` accepts ``redis://[user:password@]host[:port][/db]``, ``rediss://`` (TLS) and
``unix://`` URLs. A ``rediss://`` URL names its certificates in the query, as redis-py reads them:
``?ssl_ca_certs=/path/ca.pem`` (the CA that signed the server's certificate; default: the system's),
``&ssl_certfile=...&ssl_keyfile=...`` (a client certificate, for servers that require one),
``&ssl_cert_reqs=none`` (no verification: tests only). Other query names are refused. ``redact(url)``
is what errors and logs show: the password is never printed.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import Any
from urllib.parse import parse_qs, parse_qsl, urlsplit, urlunsplit

from coneqsa.errors import BackendUnavailableError
from coneqsa.runtime.redis._errors import BrokerError, BrokerUnreachableError

__all__ = ["connect", "redact", "translate"]

_SCHEMES = ("redis", "rediss", "unix")
#: Query names a URL may carry (redis-py's own), by scheme; anything else is a typo we refuse.
_TLS_QUERY = frozenset({"ssl_ca_certs", "ssl_ca_path", "ssl_certfile", "ssl_keyfile", "ssl_cert_reqs",
                        "ssl_check_hostname"})
_QUERY = frozenset({"db", "socket_timeout", "socket_connect_timeout", "protocol"})


def _redis() -> Any:
    try:
        import redis
    except ImportError as exc:
        raise BackendUnavailableError("redis", "redis", str(exc)) from None
    return redis


def redact(url: str) -> str:
    """``url`` with its password (in the user part, or a ``password=`` query value) replaced by ``***``;
    safe to print, whatever else is wrong with the URL (a bad port, say)."""
    try:
        parts = urlsplit(url)
    except ValueError:
        return "<unparsable Redis URL>"
    userinfo, at, host = parts.netloc.rpartition("@")
    netloc = f"{userinfo.partition(':')[0]}:***@{host}" if at and ":" in userinfo else parts.netloc
    query = "&".join(f"{name}=***" if name.lower() == "password" else f"{name}{eq}{value}"
                     for name, eq, value in (p.partition("=") for p in parts.query.split("&"))) if parts.query else ""
    return urlunsplit((parts.scheme, netloc, parts.path, query, parts.fragment))


@contextlib.contextmanager
def translate(url: str, doing: str) -> Iterator[None]:
    """Turn redis-py's exceptions raised inside the block into ours, naming ``doing`` and the redacted URL."""
    redis = _redis()
    try:
        yield
    except redis.exceptions.AuthenticationError:
        raise BrokerError(f"Redis at {redact(url)} refused the credentials while {doing}") from None
    except (redis.exceptions.ConnectionError, redis.exceptions.TimeoutError) as exc:
        raise BrokerUnreachableError(f"cannot reach Redis at {redact(url)} while {doing}: "
                                     f"{_scrub(str(exc), url)}") from None
    except redis.exceptions.RedisError as exc:
        raise BrokerError(f"Redis at {redact(url)} failed while {doing}: {_scrub(str(exc), url)}") from None


def _scrub(text: str, url: str) -> str:
    """Belt and braces: remove the password should a lower library ever echo it."""
    try:
        parts = urlsplit(url)
    except ValueError:
        return text
    secrets = [parts.password, *(v for n, v in parse_qsl(parts.query) if n.lower() == "password")]
    for pw in secrets:
        if pw:
            text = text.replace(pw, "***")
    return text


def connect(url: str, *, timeout_s: float = 10.0) -> Any:
    """A redis-py client for ``url`` (bytes responses), checked with a PING; errors are ours."""
    redis = _redis()
    scheme = url.split("://", 1)[0] if "://" in url else ""
    if scheme not in _SCHEMES:
        raise BrokerError(f"not a Redis URL: {redact(url)!r} (use redis://, rediss:// or unix://)")
    allowed = _QUERY | (_TLS_QUERY if scheme == "rediss" else frozenset())
    for name in parse_qs(urlsplit(url).query, keep_blank_values=True):
        if name not in allowed:
            raise BrokerError(f"Redis URL {redact(url)!r}: unknown query parameter {name!r}; known for {scheme}://: "
                              + ", ".join(sorted(allowed)))
    with translate(url, "connecting"):
        client = redis.Redis.from_url(url, socket_connect_timeout=timeout_s, health_check_interval=30)
        client.ping()
    return client
