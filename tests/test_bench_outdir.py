"""The pieces under the command line: output folders, the streamed dataset writer, digests, glyphs, checks."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from coneqsa.bench.checks import ArgumentError, method_list, output_file, step_budget, workers_for
from coneqsa.bench.glyphs import drawable, drawable_text
from coneqsa.bench.outdir import OutputFolder, OutputFolderError, package_digest, write_dataset_streamed
from coneqsa.bench.runner import run_episodes
from coneqsa.dataset.generator import generate_dataset
from coneqsa.dataset.io import dump_dataset, scenario_digest, with_inline_scenes
from coneqsa.dataset.schema import Dataset
from coneqsa.methods import method


@pytest.fixture(scope="module")
def ds() -> Dataset:
    return generate_dataset("test", n_scenes=2, seed=0)


@pytest.mark.parametrize("n", [0, 1, 2])
def test_streamed_dataset_has_the_canonical_bytes(ds, tmp_path, n):
    part = ds.model_copy(update={"scenarios": ds.scenarios[:n]})
    path = tmp_path / "d.json"
    write_dataset_streamed(part, path)
    assert path.read_text(encoding="utf-8") == dump_dataset(part)
    assert not list(tmp_path.glob(".tmp-*"))


def test_scenario_digest_follows_content_not_storage(ds, tmp_path):
    a, b = ds.scenarios
    assert scenario_digest(a) != scenario_digest(b)
    assert scenario_digest(a) == scenario_digest(a.model_copy())
    moved = a.model_copy(update={"max_steps": a.max_steps + 1})
    assert scenario_digest(moved) != scenario_digest(a)
    (tmp_path / "scene.json").write_text(a.scene.model_dump_json())
    by_path = a.model_copy(update={"scene": "scene.json"})
    inline = with_inline_scenes(ds.model_copy(update={"scenarios": (by_path,)}), tmp_path).scenarios[0]
    assert scenario_digest(by_path, a.scene) == scenario_digest(a) == scenario_digest(inline)


def test_the_log_header_carries_the_scenario_digest(ds):
    run = run_episodes(ds.model_copy(update={"scenarios": ds.scenarios[:1]}), ["explore-eqa"])
    header = run.episodes[0].events[0]
    assert header.scenario_digest == scenario_digest(ds.scenarios[0])


def test_finished_episodes_are_not_run_again(ds):
    one = ds.model_copy(update={"scenarios": ds.scenarios[:1]})
    first = run_episodes(one, ["explore-eqa", "coneqsa"])
    seen = []
    again = run_episodes(one, ["explore-eqa", "coneqsa"], finished={("explore-eqa", 0): first.episodes[0]},
                         on_done=seen.append)
    assert [e.method for e in seen] == ["coneqsa"]
    assert again.episodes[0] is first.episodes[0] and again.episodes[1].events == first.episodes[1].events


def test_folder_refuses_results_unless_resume_or_force(ds, tmp_path):
    out = tmp_path / "b"
    folder = OutputFolder.open(out, resume=False, force=False)
    config = method("explore-eqa")
    one = ds.model_copy(update={"scenarios": ds.scenarios[:1]})
    assert folder.begin(one, [config], 0) == {}
    for ep in run_episodes(one, [config]).episodes:
        folder.save(ep)
    with pytest.raises(OutputFolderError, match="already holds results"):
        OutputFolder.open(out, resume=False, force=False)
    with pytest.raises(OutputFolderError, match="exclude"):
        OutputFolder.open(out, resume=True, force=True)
    finished = OutputFolder.open(out, resume=True, force=False).begin(one, [config], 0)
    assert list(finished) == [("explore-eqa", 0)]
    assert OutputFolder.open(out, resume=True, force=False).begin(one, [config], seed=1) == {}  # other seed
    forced = OutputFolder.open(out, resume=False, force=True)
    assert (out / "logs").exists()  # open() only checks
    assert forced.begin(one, [config], 0) == {}
    assert not list((out / "logs").glob("*/*")) and not (out / "episodes").exists()


def test_a_record_whose_log_changed_is_not_reused(ds, tmp_path):
    out = tmp_path / "b"
    config = method("explore-eqa")
    one = ds.model_copy(update={"scenarios": ds.scenarios[:1]})
    folder = OutputFolder.open(out, resume=False, force=False)
    folder.begin(one, [config], 0)
    folder.save(run_episodes(one, [config]).episodes[0])
    log = next((out / "logs").glob("*/*.jsonl"))
    log.write_text(log.read_text().replace('"t":0.0', '"t":0.5', 1))
    assert OutputFolder.open(out, resume=True, force=False).begin(one, [config], 0) == {}


def test_folder_that_is_a_file_or_under_a_file(tmp_path):
    f = tmp_path / "f"
    f.write_text("x")
    with pytest.raises(OutputFolderError, match="is a file"):
        OutputFolder.open(f, resume=False, force=False)
    with pytest.raises(OutputFolderError, match="cannot write"):
        OutputFolder.open(f / "sub", resume=False, force=False)


def test_checks(tmp_path):
    assert method_list("all", ["a", "b"]) == ["a", "b"]
    assert method_list(" b , a", ["a", "b"]) == ["b", "a"]
    for bad in ("", ",", "a,c", "a,a"):
        with pytest.raises(ArgumentError):
            method_list(bad, ["a", "b"])
    from coneqsa.bench.checks import cpu_count

    n, note = workers_for(10**6)
    assert n == cpu_count() and note is not None and "1000000" in note and f"using {n}" in note
    assert workers_for(1) == (1, None)
    assert step_budget(16.0) == 12 and step_budget(0.0) == 1
    with pytest.raises(ArgumentError, match="ending in"):
        output_file(tmp_path / "x.txt", "--out", (".png",))
    assert output_file(tmp_path / "new" / "deeper" / "x.png", "--out", (".png",)).name == "x.png"


def test_glyphs_keep_what_the_font_has_and_replace_the_rest():
    assert drawable_text("plain") == ("plain", ())
    assert drawable_text("café → 5 m²")[0] == "café → 5 m²"
    text, _ = drawable_text("\U0010fffd stove")  # a private-use code point no font has
    assert text == "? stove"


def test_a_figure_with_cjk_and_emoji_saves_without_warnings(tmp_path):
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_title("炉子开着吗？ 🔥️")
    ax.text(0.1, 0.5, "Is the stove on? 🔥 厨房")
    ax.set_yticks([0, 1], ["厨房", "ok"])
    drawable(fig)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig.savefig(tmp_path / "x.png")
    assert Path(tmp_path / "x.png").stat().st_size > 0


def test_package_digest_follows_data_files_as_well_as_code(tmp_path: Path) -> None:
    """A resumed run must not reuse episodes made with another vocabulary or commonsense table: the code
    version covers the package's data files, not only its modules; compiled caches do not count."""
    (tmp_path / "data").mkdir()
    (tmp_path / "m.py").write_text("x = 1\n")
    (tmp_path / "data" / "household.toml").write_text("[a]\n")
    first = package_digest(tmp_path)
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "m.cpython-311.pyc").write_bytes(b"\0cache")
    assert package_digest(tmp_path) == first
    (tmp_path / "data" / "household.toml").write_text("[b]\n")
    assert package_digest(tmp_path) != first
