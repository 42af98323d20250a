"""Blocks kept on disk (CONEQSA_CACHE_DIR) give the same datasets as blocks built, and a changed, damaged
or unwritable cache only costs the time of building again."""

from __future__ import annotations

import pytest

from coneqsa.dataset import block_cache
from coneqsa.dataset import generator as gen
from coneqsa.dataset.block_cache import CACHE_ENV
from coneqsa.dataset.io import dump_dataset


@pytest.fixture
def small_blocks(monkeypatch: pytest.MonkeyPatch, fresh_blocks: None) -> list[int]:
    """Blocks of 3 scenes (the same code, a fraction of the houses), no block reused unless a test's own
    cache holds it; returns the list of house seeds built, in order."""
    monkeypatch.setattr(gen, "BLOCK_SCENES", 3)
    built: list[int] = []
    real = gen.generate_scene

    def counting(seed: int, *args, **kwargs):
        built.append(seed)
        return real(seed, *args, **kwargs)

    monkeypatch.setattr(gen, "generate_scene", counting)
    return built


def _dump(n: int = 5) -> str:
    return dump_dataset(gen.generate_dataset("val", n, 2))


def test_a_cached_block_is_read_back_as_built_and_builds_no_house(small_blocks, tmp_path, monkeypatch):
    built_fresh = _dump()
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    assert _dump() == built_fresh
    assert len(list(tmp_path.glob("block-val-seed2-*x3-*.json"))) == 2  # two blocks of 3 for 5 scenes
    small_blocks.clear()
    assert _dump() == built_fresh
    assert small_blocks == []  # read back from disk: no house built


def test_a_damaged_block_file_is_built_again(small_blocks, tmp_path, monkeypatch):
    built_fresh = _dump(3)
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    _dump(3)
    (file,) = tmp_path.glob("block-*.json")
    file.write_text(file.read_text()[:1000])  # truncated
    small_blocks.clear()
    assert _dump(3) == built_fresh
    assert small_blocks  # built again
    small_blocks.clear()
    assert _dump(3) == built_fresh and small_blocks == []  # and the rewritten file is whole


def test_other_code_or_block_size_misses_the_cache(small_blocks, tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    _dump(3)
    monkeypatch.setattr(block_cache, "code_digest", lambda: "f" * 64)  # as after an edit of the package
    small_blocks.clear()
    _dump(3)
    assert small_blocks and len(list(tmp_path.glob("block-*.json"))) == 2
    monkeypatch.setattr(gen, "BLOCK_SCENES", 4)
    small_blocks.clear()
    _dump(3)
    assert small_blocks and len(list(tmp_path.glob("block-*x4-*.json"))) == 1


def test_an_unwritable_cache_folder_is_skipped(small_blocks, tmp_path, monkeypatch):
    built_fresh = _dump(3)
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv(CACHE_ENV, str(blocker / "cache"))
    assert _dump(3) == built_fresh


def test_the_code_digest_changes_with_any_source_or_data_file(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    (tmp_path / "generator.py").write_text("x = 1\n")
    (tmp_path / "data" / "household.toml").write_text("[[category]]\n")
    monkeypatch.setattr(block_cache, "_PACKAGE", tmp_path)
    digest = block_cache.code_digest.__wrapped__
    first = digest()
    (tmp_path / "data" / "household.toml").write_text("[[category]]\nname = 'x'\n")
    second = digest()
    (tmp_path / "generator.py").write_text("x = 2\n")
    third = digest()
    (tmp_path / "generator.cpython-311.pyc").write_bytes(b"compiled")  # compiled files are not sources
    assert len({first, second, third}) == 3 and digest() == third
