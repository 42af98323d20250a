"""``coneqsa.toml``: which backend plays each reasoning role, and the perception, retrieval and
environment backends. ``load_config`` checks a file and names every bad field.

The names load lazily (PEP 562) so that the command line, which registers ``config.cli``, stays quick.
"""

from __future__ import annotations

import importlib

_EXPORTS: dict[str, str] = {
    "ROLES": "coneqsa.config.models",
    "AnnotatorSettings": "coneqsa.config.models",
    "CacheSettings": "coneqsa.config.models",
    "CircuitSettings": "coneqsa.config.models",
    "ConeqsaConfig": "coneqsa.config.models",
    "EmbedderSettings": "coneqsa.config.models",
    "EnvironmentSettings": "coneqsa.config.models",
    "RoleSettings": "coneqsa.config.models",
    "ConfigError": "coneqsa.config.loader",
    "load_config": "coneqsa.config.loader",
    "parse_config": "coneqsa.config.loader",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'coneqsa.config' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_EXPORTS})
