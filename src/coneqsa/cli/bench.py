"""``coneqsa run``, ``bench``, ``tune`` and ``methods``: run and score the named methods.

``bench`` and ``run`` write each episode as it finishes, so that Ctrl-C keeps them and ``--resume`` ends
the run with the bytes an uninterrupted one writes. Plain functions, registered on the app by
``coneqsa.cli``; heavy imports stay inside them.
"""

from __future__ import annotations

import gc
import shlex
import sys
from dataclasses import replace
from pathlib import Path
from typing import Annotated

import typer

from coneqsa.cli.console import STATE as _state
from coneqsa.cli.console import err as _err
from coneqsa.cli.console import info as _info
from coneqsa.cli.console import out as _out
from coneqsa.cli.console import progress as _progress
from coneqsa.cli.console import say as _say
from coneqsa.cli.options import (
    CONFIG,
    FORCE,
    FORMAT,
    MAX_SCENES,
    PERCEPTION,
    RESUME,
    Format,
    Perception,
    Protocol,
    check_split,
    read_config,
)
from coneqsa.cli.options import workers as _workers

__all__ = ["bench", "methods", "run", "tune"]


def _load(dataset: Path | None, scenes: int, workers: int = 1):
    """The dataset at ``dataset`` with its scenes inline or, when None, the default test split in memory
    (its houses built over ``workers`` processes)."""
    from coneqsa.bench.checks import existing_file, workers_for
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.dataset.io import load_dataset, with_inline_scenes

    if dataset is None:
        return generate_dataset(split="test", n_scenes=scenes, seed=0, workers=workers_for(workers)[0])
    existing_file(dataset, "--dataset", "CAEQs dataset file")
    return with_inline_scenes(load_dataset(dataset), dataset.parent)


def _load_episode_code() -> None:
    """Import what the episode workers run, and start numba (its first use costs about 0.3 s in each
    process), here, before the workers are forked: they inherit both instead of each paying for them."""
    import numpy as np

    import coneqsa.bench.runner
    import coneqsa.bench.tables
    import coneqsa.perception.simulated
    import coneqsa.runtime.embedded
    import coneqsa.runtime.stack  # noqa: F401
    from coneqsa.sim.navgrid import NavGrid

    NavGrid(np.ones((1, 1), dtype=bool), (0.0, 0.0), 1.0)
    gc.freeze()  # what is loaded now lives as long as the process: no full collection need walk it again


def _resume_hint() -> str:
    if not _state.argv:
        return "run the same command again with --resume"
    args = [a for a in _state.argv if a != "--force"]
    return shlex.join(["coneqsa", *args, *([] if "--resume" in args else ["--resume"])])


def _reference(score) -> dict:
    from coneqsa.methods import method
    from coneqsa.reference_protocol import reference_for

    return reference_for(score.results, method(score.method))


def _profile(cfg, perception: Perception | None) -> str:
    """The run's perception profile from --perception and the config's ``annotator.profile``; a conflict is
    refused here, before the output folder is touched."""
    from coneqsa.runtime.stack import run_profile

    return run_profile(cfg, perception.value if perception is not None else None)


def _run_methods(ds, names: list[str], *, workers: int, seed: int, folder, reference: bool = False,
                 perception: str = "realistic", runner=None, config=None):
    """Run ``names`` on ``ds`` into the checked ``folder``, streaming each episode; score the run.

    Ctrl-C keeps every finished episode, says how to resume and exits 130."""
    from coneqsa.bench.runner import run_episodes
    from coneqsa.bench.tables import score_run, write_outputs
    from coneqsa.methods import method

    # Another profile than the default is resolved into each config, so that --resume never mixes profiles.
    configs = [m if perception == "realistic" else replace(m, perception=m.perception_profile(perception))
               for m in (method(n) for n in names)]
    out, resume = folder.path, folder.resume
    total = len(names) * len(ds.scenarios)
    workers = _workers(workers, total)
    finished = folder.begin(ds, configs, seed, config)
    if resume:
        again = (f"; {folder.mismatched} finished with other code, method settings, seed, scenario or --config "
                 "run again"
                 if folder.mismatched else "")
        _say(_info(), f"resuming {out}: {len(finished)} of {total} episodes already finished{again}")
    done = [len(finished)]
    with _progress() as bar:
        task = bar.add_task("episodes", total=total, completed=len(finished))

        def keep(ep) -> None:
            folder.save(ep)
            done[0] += 1
            bar.advance(task)

        try:
            if runner is not None:
                run = runner(ds, configs, workers=workers, seed=seed, on_done=keep, finished=finished, config=config)
            else:
                run = run_episodes(ds, configs, workers=workers, seed=seed, on_done=keep, finished=finished,
                                   perception=perception, config=config)
        except KeyboardInterrupt:
            bar.stop()
            _say(_err(), f"interrupted: {done[0]} of {total} episodes finished and kept in {out}")
            _say(_err(), f"resume with: {_resume_hint()}", wrap=False)
            raise typer.Exit(130) from None
    scores = score_run(run, names)
    ref = {s.method: _reference(s) for s in scores} if reference else None
    write_outputs(run, scores, out, logs=False, reference=ref)
    folder.finish()
    return run, scores


def _print_scores(scores, fmt: Format, title: str | None = None, chance: float | None = None) -> None:
    from coneqsa.bench.tables import format_scores, print_tables

    if fmt is Format.table:
        print_tables(scores, _out(), title=title, chance=chance)
    else:
        sys.stdout.write(format_scores(scores, fmt.value))
        sys.stdout.flush()


def run(
    dataset: Annotated[Path, typer.Option("--dataset", "-d", help="CAEQs dataset JSON file.")],
    method: Annotated[str, typer.Option("--method", "-m", help="Method name (see `coneqsa methods`).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core).")] = 1,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the perception noise.")] = 0,
    resume: Annotated[bool, RESUME] = False,
    force: Annotated[bool, FORCE] = False,
    fmt: Annotated[Format, FORMAT] = Format.table,
    perception: Annotated[Perception | None, PERCEPTION] = None,
    config: Annotated[Path | None, CONFIG] = None,
) -> None:
    """Run one method on a dataset: episode logs, per-question results and the summary."""
    from coneqsa.bench.checks import method_list
    from coneqsa.bench.outdir import OutputFolder
    from coneqsa.methods import method_names

    names = method_list(method, method_names(), "--method")
    cfg = read_config(config)
    profile = _profile(cfg, perception)
    folder = OutputFolder.open(out, resume=resume, force=force)
    ds = _load(dataset, 0)
    run_, scores = _run_methods(ds, names, workers=workers, seed=seed, folder=folder, perception=profile,
                                config=cfg)
    _print_scores(scores, fmt, title=f"{', '.join(names)} on {dataset.name} (95% bootstrap CI over scenarios)")
    _say(_info(), f"wrote {out}/summary.json, questions.csv and logs/ ({run_.wall_s:.1f} s)")


def bench(
    dataset: Annotated[Path | None, typer.Option("--dataset", "-d",
                       help="CAEQs dataset; default: the test split (40 scenes, seed 0) generated in memory.")] = None,
    methods: Annotated[str, typer.Option(help="'all' or a comma-separated list of method names.")] = "all",
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core); results do not "
                                         "depend on it.")] = 1,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("runs/bench"),
    seed: Annotated[int, typer.Option(min=0, help="Seed of the perception noise.")] = 0,
    scenes: Annotated[int, typer.Option(min=1, max=MAX_SCENES, help="Scenes of the generated default split.")] = 40,
    resume: Annotated[bool, RESUME] = False,
    force: Annotated[bool, FORCE] = False,
    fmt: Annotated[Format, FORMAT] = Format.table,
    protocol: Annotated[Protocol, typer.Option(help="'ours', or 'reference' to add the authors' evaluator "
                                               "(summary.json: a 'reference' object per method).")] = Protocol.ours,
    perception: Annotated[Perception | None, PERCEPTION] = None,
    runtime: Annotated[str, typer.Option(help="embedded, or redis: lockstep over `coneqsa serve all`.")] = "embedded",
    executor: Annotated[str, typer.Option(help="local, or workers: episodes run by `coneqsa worker`.")] = "local",
    redis: Annotated[str | None, typer.Option("--redis", envvar="CONEQSA_REDIS", show_default=False,
                     help="Redis URL for --runtime redis or --executor workers.")] = None,
    config: Annotated[Path | None, CONFIG] = None,
) -> None:
    """Reproduce the paper's Tables I and II (plus the oracle bound) with 95% bootstrap intervals."""
    from coneqsa.bench.checks import workers_for
    from coneqsa.dataset.generator import generate_dataset

    checked = []

    def check() -> None:
        from coneqsa.bench.checks import method_list
        from coneqsa.bench.outdir import OutputFolder
        from coneqsa.methods import method_names
        from coneqsa.runtime.redis.cli import bench_runner

        names = method_list(methods, method_names())
        runner = bench_runner(runtime, executor, redis)
        if executor == "workers" and (perception is not None or config is not None):
            raise typer.BadParameter("`coneqsa worker` runs each method by name on the symbolic backends; use "
                                     "--runtime redis or a local run", param_hint="--perception/--config")
        cfg = read_config(config)
        profile = _profile(cfg, perception)
        checked.append((names, runner, cfg, profile, OutputFolder.open(out, resume=resume, force=force)))
        _load_episode_code()

    # The options are checked (and the episode code loaded) while the default split's houses are built in
    # worker processes; a given dataset is read after the checks. No garbage collection meanwhile: its
    # full passes over the modules being loaded cost about 0.2 s, and those modules are frozen out of the
    # collector's reach once loaded (``_load_episode_code``).
    gc.disable()
    try:
        if dataset is None:
            ds = generate_dataset(split="test", n_scenes=scenes, seed=0, workers=workers_for(workers)[0],
                                  meanwhile=check)
        else:
            check()
            ds = _load(dataset, scenes, workers)
    finally:
        gc.enable()
    names, runner, cfg, profile, folder = checked[0]
    run_, scores = _run_methods(ds, names, workers=workers, seed=seed, folder=folder,
                                reference=protocol is Protocol.reference, perception=profile,
                                runner=runner, config=cfg)
    from coneqsa.bench.tables import chance_accuracy

    _print_scores(scores, fmt, chance=chance_accuracy(ds))
    if protocol is Protocol.reference and fmt is Format.table:
        from coneqsa.reference_protocol import reference_table

        _out().print(reference_table({s.method: _reference(s) for s in scores}))
    n_ep = len(run_.episodes)
    steps = sum(e.steps for e in run_.episodes)
    cpu = sum(e.wall_s for e in run_.episodes)
    info = _info()
    _say(info, f"{n_ep} episodes, {steps} steps in {run_.wall_s:.1f} s wall on {run_.workers} worker(s)")
    _say(info, f"{cpu / max(n_ep, 1):.3f} s per episode, {1000 * cpu / max(steps, 1):.2f} ms per step")
    _say(info, f"wrote {out}/: summary.json, intervals.json, questions.csv, logs/")


def tune(
    split: Annotated[str, typer.Option(help="val or train; the test split is refused.")] = "val",
    scenes: Annotated[int, typer.Option(min=1, max=MAX_SCENES, help="Scenes of the generated split.")] = 40,
    seed: Annotated[int, typer.Option(min=0, help="Dataset seed.")] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core).")] = 1,
    cost: Annotated[bool, typer.Option("--cost", help="Tune the cost weight w_c, the other weights fixed.")] = False,
) -> None:
    """Pick the priority weights on the validation split by grid search; prints the best weights."""
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.bench.tune import COST_GRID, GRID, tune_cost_weight, tune_weights

    if check_split(split) == "test":
        raise ArgumentError("--split test: weights are never chosen on the test split; use --split val")
    workers = _workers(workers, scenes)
    if cost:
        best_c, rows = tune_cost_weight(split=split, n_scenes=scenes, seed=seed, workers=workers,
                                        on_candidate=lambda line: _say(_out(), line))
        for row in rows[:5]:
            _say(_out(), row)
        _say(_out(), f"best cost weight w_c = {best_c} (of {len(COST_GRID)} candidates)")
        return
    n = len(GRID["w_u"]) * len(GRID["w_s"]) * len(GRID["w_r"])
    with _progress() as bar:
        task = bar.add_task("candidates", total=n)

        def seen(line: str) -> None:
            bar.console.print(line, markup=False)
            bar.advance(task)

        best, table = tune_weights(split=split, n_scenes=scenes, seed=seed, workers=workers, on_candidate=seen)
    for row in table[:5]:
        _say(_out(), row)
    _say(_out(), f"best weights (w_u, w_s, w_r, w_d) = {best}")


def methods() -> None:
    """List the named methods."""
    from coneqsa.methods import METHODS

    for m in METHODS.values():
        _say(_out(), f"{m.name:14s} {m.description}")
