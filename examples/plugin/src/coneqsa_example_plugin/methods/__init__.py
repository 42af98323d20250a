"""The plugin's methods: the method files beside this module, as coneqsa reads any method file."""

from __future__ import annotations

from importlib.resources import files

from coneqsa.methods import MethodSpec


def methods() -> list[MethodSpec]:
    """Every ``*.toml`` of this folder (the ``coneqsa.methods`` entry point)."""
    folder = files(__package__)
    return [MethodSpec.from_toml(f.read_text(encoding="utf-8"), f"{__package__}/{f.name}")
            for f in sorted(folder.iterdir(), key=lambda f: f.name) if f.name.endswith(".toml")]
