"""``coneqsa scene``, ``show`` and ``report``: draw a house, draw an episode, write a bench run's report.

Plain functions, registered on the app by ``coneqsa.cli``; matplotlib and the other heavy imports stay
inside them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from coneqsa.cli.console import info as _info
from coneqsa.cli.console import out as _out
from coneqsa.cli.console import progress as _progress
from coneqsa.cli.console import say as _say
from coneqsa.cli.console import status as _status
from coneqsa.cli.options import FIGURE_SUFFIXES
from coneqsa.cli.options import workers as _workers

__all__ = ["report", "scene", "show"]


def scene(
    out: Annotated[Path, typer.Option("--out", "-o", help="Picture to write (.png, .pdf, .svg, .jpg).")],
    seed: Annotated[int, typer.Option(min=0, help="Scene seed.")] = 0,
    spec: Annotated[Path | None, typer.Option(help="Draw this scene-spec JSON instead of generating one.")] = None,
    save_spec: Annotated[Path | None, typer.Option(help="Also write the scene spec JSON here.")] = None,
) -> None:
    """Draw a top-down picture of a generated (or hand-written) house: rooms, doors, objects."""
    from coneqsa.bench.checks import existing_file, output_file

    output_file(out, "--out", FIGURE_SUFFIXES)
    if spec is not None:
        existing_file(spec, "--spec", "scene-spec JSON file")
    if save_spec is not None:
        output_file(save_spec, "--save-spec")
    from coneqsa.errors import writing
    from coneqsa.sim.scenegen import generate_scene
    from coneqsa.sim.spec import read_scene, write_scene
    from coneqsa.sim.topdown import save_scene_image

    s = read_scene(spec) if spec is not None else generate_scene(seed)
    with writing(out):
        out.parent.mkdir(parents=True, exist_ok=True)
    save_scene_image(s, out)
    if save_spec is not None:
        with writing(save_spec):
            save_spec.parent.mkdir(parents=True, exist_ok=True)
        write_scene(s, save_spec)
    _say(_info(), f"wrote {out} (scene {s.id}: {len(s.rooms)} rooms, {len(s.objects)} objects)")


def show(
    log: Annotated[Path, typer.Argument(help="Episode log, e.g. DIR/logs/<method>/<scenario>.jsonl.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Figure to write (.png; .gif with --animate).")],
    dataset: Annotated[Path | None, typer.Option("--dataset", "-d",
                       help="Dataset holding the scene; default: dataset.json of the bench folder of LOG.")] = None,
    animate: Annotated[bool, typer.Option("--animate", help="Write a step-by-step GIF instead.")] = False,
    frames: Annotated[int, typer.Option(min=2, help="Most GIF frames; steps are subsampled to fit.")] = 60,
) -> None:
    """Draw one episode: floor plan with the trajectory by question, and a timeline of the questions."""
    from coneqsa.bench.checks import ArgumentError, check_log_scene, existing_file, output_file

    existing_file(log, "LOG", "episode log (.jsonl)")
    if animate and out.suffix.lower() != ".gif":
        raise ArgumentError(f"--out {out}: --animate writes a GIF; name a .gif file")
    output_file(out, "--out", (".gif",) if animate else FIGURE_SUFFIXES)
    if dataset is not None:
        existing_file(dataset, "--dataset", "CAEQs dataset file")
    check_log_scene(log, dataset)
    if animate:
        from coneqsa.bench.figures import save_episode_animation

        with _progress() as bar:
            task = bar.add_task("frames", total=None)
            path = save_episode_animation(log, out, dataset=dataset, max_frames=frames,
                                          on_frame=lambda i, n: bar.update(task, completed=i, total=n))
    else:
        from coneqsa.bench.figures import save_episode_figure

        with _status(f"drawing {log.name}"):
            path = save_episode_figure(log, out, dataset=dataset)
    _say(_out(), f"wrote {path}")


def report(
    bench_dir: Annotated[Path, typer.Argument(help="Bench output folder (summary.json, questions.csv, logs/).")],
    out: Annotated[Path | None, typer.Option("--out", "-o", help="HTML file; default: DIR/report.html.")] = None,
    episodes: Annotated[str | None, typer.Option(help="Methods with an episode figure per scenario: a comma-"
                                                 "separated list, 'all' or 'none'; default: coneqsa and "
                                                 "explore-eqa where the bench has them.")] = None,
    max_scenarios: Annotated[int | None, typer.Option(min=0, help="Episode figures for the first N scenarios "
                                                      "only (default: all).")] = None,
    workers: Annotated[int, typer.Option(min=1, help="Processes drawing the episode figures (at most one per "
                                         "core).")] = 1,
) -> None:
    """Write a self-contained HTML report of a bench run: tables, charts and episode figures."""
    from coneqsa.bench.checks import ArgumentError, method_list, output_file
    from coneqsa.bench.report import build_report, read_bench

    if not bench_dir.is_dir():
        raise ArgumentError(f"DIR {bench_dir}: not a folder; pass a bench output folder (coneqsa bench --out)")
    target = out if out is not None else bench_dir / "report.html"
    output_file(target, "--out", (".html", ".htm"))
    bench_ = read_bench(bench_dir)
    if not bench_.methods:
        raise ArgumentError(f"DIR {bench_dir}: summary.json holds no method; rerun the bench with --methods")
    if episodes is None:
        names = [m for m in ("coneqsa", "explore-eqa") if m in bench_.methods]
    else:
        names = [] if episodes.strip() == "none" else method_list(episodes, bench_.methods, "--episodes")
    workers = _workers(workers)
    with _progress() as bar:
        task = bar.add_task("episode figures", total=None)
        text = build_report(bench_, episode_methods=names, max_scenarios=max_scenarios, workers=workers,
                            on_progress=lambda i, n, _w: bar.update(task, completed=i, total=n))
    from coneqsa.bench.outdir import atomic_write_text

    atomic_write_text(target, text)
    _say(_out(), f"wrote {target} ({len(text.encode('utf-8')) / 1e6:.1f} MB)")
