"""scripts/readme_figures.py: the README's generated blocks and showcase record follow the bench, and --check
fails when they do not. A 2-scene bench stands in for the default one (which .ci/run checks for real)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

_ROOT = Path(__file__).resolve().parents[1]
_SCRIPT = _ROOT / "scripts" / "readme_figures.py"
_METHODS = ["coneqsa", "explore-eqa", "memory-eqa", "wo-scope", "wo-urgency", "coneqsa-paper-weights", "wo-priority",
            "coneqsa-reference", "oracle", "blind"]
_README = """# title

text before

<!-- readme_figures:results -->
stale results
<!-- /readme_figures:results -->

between

<!-- readme_figures:showcase -->
<!-- /readme_figures:showcase -->

after
"""


@pytest.fixture(scope="module")
def rf():
    spec = importlib.util.spec_from_file_location("readme_figures", _SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["readme_figures"] = mod  # dataclasses look their module up while the class is built
    spec.loader.exec_module(mod)
    yield mod
    sys.modules.pop("readme_figures", None)


@pytest.fixture(scope="module")
def small_bench(tmp_path_factory) -> tuple[Path, dict]:
    """A 2-scene bench folder as `coneqsa bench --protocol reference` writes it, and its reference objects."""
    from coneqsa.bench.runner import run_episodes
    from coneqsa.bench.tables import score_run, write_outputs
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.methods import resolve
    from coneqsa.reference_protocol import reference_for

    ds = generate_dataset("test", 2, 0)
    run = run_episodes(ds, _METHODS)
    scores = score_run(run, _METHODS, n_resamples=100)
    ref = {s.method: reference_for(s.results, resolve(s.method)) for s in scores}
    out = tmp_path_factory.mktemp("bench")
    write_outputs(run, scores, out, ds, reference=ref)
    (out / "manifest.json").write_text(json.dumps({"dataset": {"name": ds.name, "split": "test", "digest": "d",
                                                               "scenarios": 2}, "methods": {}, "seed": 0,
                                                   "config_digest": None}))
    return out, ref


def _files(tmp_path: Path) -> tuple[Path, Path]:
    readme, docs = tmp_path / "README.md", tmp_path / "docs"
    readme.write_text(_README, encoding="utf-8")
    docs.mkdir()
    return readme, docs


def _args(bench: Path, readme: Path, docs: Path, *extra: str) -> list[str]:
    return ["--bench", str(bench), "--readme", str(readme), "--docs", str(docs), "--scenario", "test-000", *extra]


@pytest.mark.slow  # a 2-scene bench of ten methods, and the figures drawn
def test_reference_numbers_from_questions_csv_are_the_evaluators(rf, small_bench):
    """The 'beside the paper' columns equal what `coneqsa bench --protocol reference` records."""
    root, ref = small_bench
    bench = rf.read_bench(root)
    for name in _METHODS:
        got = rf.reference_numbers(bench, name)
        assert {k: got[k] for k in ("acc", "dar", "ns", "nuwl")} == {k: ref[name][k] for k in ("acc", "dar", "ns",
                                                                                                  "nuwl")}, name


@pytest.mark.slow  # a 2-scene bench of ten methods, and the figures drawn
def test_write_then_check_is_current_and_only_the_blocks_change(rf, small_bench, tmp_path):
    root, _ = small_bench
    readme, docs = _files(tmp_path)
    assert rf.main(_args(root, readme, docs, "--any-bench", "--check")) == 1  # the blocks are stale
    assert rf.main(_args(root, readme, docs, "--any-bench")) == 0
    text = readme.read_text(encoding="utf-8")
    assert text.startswith("# title\n\ntext before\n\n") and text.endswith("\n\nafter\n") and "\n\nbetween\n\n" in text
    assert "stale results" not in text and "| ConEQsA (Ours) | `coneqsa` |" in text
    assert "| `wo-scope` | = coneqsa |" in text  # identical by construction, as the terminal says
    assert all((docs / f"episode_{m}.png").is_file() for m in ("coneqsa", "explore-eqa"))
    data = json.loads((docs / "showcase.json").read_text(encoding="utf-8"))
    assert set(data["episodes"]) == {"coneqsa", "explore-eqa"} and data["scenario"] == "test-000"
    assert rf.main(_args(root, readme, docs, "--any-bench", "--check")) == 0


@pytest.mark.slow  # a 2-scene bench of ten methods, and the figures drawn
def test_check_fails_on_a_changed_number_or_a_changed_episode(rf, small_bench, tmp_path, capsys):
    root, _ = small_bench
    readme, docs = _files(tmp_path)
    assert rf.main(_args(root, readme, docs, "--any-bench")) == 0
    good = readme.read_text(encoding="utf-8")
    cell = good.split("| `coneqsa` | ", 1)[1].split(" ", 1)[0]  # Table I's Acc of coneqsa, e.g. 0.400
    readme.write_text(good.replace(f"| `coneqsa` | {cell} ", "| `coneqsa` | 9.999 ", 1), encoding="utf-8")
    capsys.readouterr()
    assert rf.main(_args(root, readme, docs, "--any-bench", "--check")) == 1
    out = capsys.readouterr().out
    assert "-| `coneqsa` | 9.999" in out and f"+| `coneqsa` | {cell}" in out
    readme.write_text(good, encoding="utf-8")
    record = json.loads((docs / "showcase.json").read_text(encoding="utf-8"))
    record["episodes"]["coneqsa"]["questions"][0]["answered_s"] = -1.0  # the figure's data no longer the log's
    (docs / "showcase.json").write_text(json.dumps(record, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    assert rf.main(_args(root, readme, docs, "--any-bench", "--check")) == 1
    assert "showcase.json" in capsys.readouterr().out


@pytest.mark.slow  # a 2-scene bench of ten methods, and the figures drawn
def test_only_the_default_bench_feeds_the_readme(rf, small_bench, tmp_path, capsys):
    root, _ = small_bench
    readme, docs = _files(tmp_path)
    assert rf.main(_args(root, readme, docs)) == 1
    err = capsys.readouterr().err
    assert "not the README's default bench" in err and "dataset scenarios is 2, not 40" in err
    assert readme.read_text(encoding="utf-8") == _README  # nothing written


@pytest.mark.slow  # a 2-scene bench of ten methods, and the figures drawn
def test_a_readme_without_its_markers_is_one_line_naming_them(rf, small_bench, tmp_path, capsys):
    root, _ = small_bench
    readme, docs = _files(tmp_path)
    readme.write_text("# no markers\n", encoding="utf-8")
    assert rf.main(_args(root, readme, docs, "--any-bench", "--check")) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "<!-- readme_figures:results -->" in err[0] and str(readme) in err[0]


def test_the_readme_holds_each_generated_block_once_and_the_papers_numbers(rf):
    text = (_ROOT / "README.md").read_text(encoding="utf-8")
    for name in ("results", "showcase"):
        begin, end = rf._markers(name)
        assert text.count(begin) == 1 and text.count(end) == 1 and text.index(begin) < text.index(end)
    for row in (*rf.PAPER_TABLE_I, *rf.PAPER_TABLE_II):
        line = next(ln for ln in text.splitlines() if ln.startswith(f"| {row.printed} | `{row.ours}` |"))
        cells = [c.strip() for c in line.strip("|").split("|")]
        assert [float(c) for c in cells[3::2]] == [row.acc, row.dar, row.ns, row.nuwl], line


def test_ci_runs_the_readmes_test_command_and_it_is_the_full_suite():
    """The set-up's one command ends in the full suite's pytest line, and .ci/run runs that very line."""
    readme = (_ROOT / "README.md").read_text(encoding="utf-8")
    line = next(ln for ln in readme.splitlines() if ln.startswith("python3 -m venv") and "pytest" in ln)
    command = line.split("&&")[-1].strip()
    assert command.startswith("python -m pytest") and "--full" in command.split()
    ci = (_ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert any(ln.split("#")[0].strip() == command for ln in ci), command
    assert any("scripts/readme_figures.py --check" in ln and not ln.lstrip().startswith("#") for ln in ci)
