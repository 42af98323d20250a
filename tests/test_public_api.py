"""The package's public names are exactly ``__all__``, each one exists, and importing stays light."""

from __future__ import annotations

import importlib
import subprocess
import sys

import coneqsa


def test_every_name_in_all_resolves():
    missing = [n for n in coneqsa.__all__ if not hasattr(coneqsa, n)]
    assert missing == []
    assert len(set(coneqsa.__all__)) == len(coneqsa.__all__)
    assert coneqsa.method("coneqsa").name == "coneqsa"


def test_each_export_comes_from_the_module_named_for_it():
    for name, module in coneqsa._EXPORTS.items():
        assert getattr(importlib.import_module(module), name) is getattr(coneqsa, name)


def test_an_unknown_name_is_an_attribute_error():
    try:
        coneqsa.no_such_thing  # noqa: B018
    except AttributeError as exc:
        assert "no_such_thing" in str(exc)
    else:
        raise AssertionError("expected AttributeError")


def test_the_command_line_starts_without_heavy_imports():
    """``coneqsa --help`` must not import numba, faiss or matplotlib (it stays instant)."""
    code = ("import sys, coneqsa, coneqsa.cli; "
            "print(sorted(m for m in ('numba', 'faiss', 'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
