"""The ``coneqsa`` command line: generate and validate CAEQs data, draw scenes, run and score methods.

Heavy imports happen inside each command so that ``coneqsa --help`` stays instant. Paths and options are
checked before any work starts, and every error of our own or of the option parser prints as one line
naming the option and what to do (``--debug`` shows the traceback); bad datasets list every problem.
``bench`` and ``run`` write each episode as it finishes, so that Ctrl-C keeps them and ``--resume`` ends
the run with the bytes an uninterrupted one writes.
"""

from __future__ import annotations

import shlex
import sys
from dataclasses import replace
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer

from coneqsa.errors import ConEQsAError, ValidationError

try:  # typer >= 0.20 vendors click
    from typer._click import exceptions as _click_exc
except ImportError:  # pragma: no cover - older typer depends on click itself
    import click.exceptions as _click_exc  # type: ignore[no-redef]

app = typer.Typer(
    name="coneqsa",
    help="Embodied Questions Answering: the ConEQsA framework and the CAEQs benchmark, offline by default.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

#: The generator's splits (``coneqsa.dataset.generator.SPLITS``; a test keeps the two equal).
SPLITS: tuple[str, ...] = ("test", "val", "train")
_GLOBAL_FLAGS = ("--quiet", "-q", "--debug")
#: Above this many scenes ``generate`` states the size it will write; above the cap it refuses.
_BIG_SCENES, _MAX_SCENES = 1_000, 5_000
_BYTES_PER_SCENE, _SECONDS_PER_SCENE = 27_000, 0.04  # measured on the default generator (README, Speed)
_FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


class Format(StrEnum):
    table = "table"
    markdown = "markdown"
    csv = "csv"
    json = "json"


class Protocol(StrEnum):
    ours = "ours"
    reference = "reference"


class Perception(StrEnum):
    realistic = "realistic"
    clean = "clean"
    perfect = "perfect"


_PERCEPTION = typer.Option("--perception", help="Perception profile: realistic (persistent errors, room types), "
                           "clean (per-view errors only) or perfect; the oracle always sees perfectly, the floors "
                           "see nothing.")


from coneqsa.cli_console import STATE as _state  # noqa: E402
from coneqsa.cli_console import err as _err  # noqa: E402
from coneqsa.cli_console import info as _info  # noqa: E402
from coneqsa.cli_console import out as _out  # noqa: E402
from coneqsa.cli_console import say as _say  # noqa: E402


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors (anywhere on the line).")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print only results and errors (anywhere on the "
                                        "line).")] = False,
) -> None:
    _state.debug, _state.quiet = _state.debug or debug, _state.quiet or quiet


def _split(split: str, option: str = "--split") -> str:
    from coneqsa.bench.checks import ArgumentError

    if split not in SPLITS:
        raise ArgumentError(f"{option} {split!r}: unknown split; use one of {', '.join(SPLITS)}")
    return split


@app.command()
def generate(
    out: Annotated[Path, typer.Option("--out", "-o", help="Dataset JSON file to write.")],
    split: Annotated[str, typer.Option(help="test, val or train (the splits' scenes are disjoint).")] = "test",
    scenes: Annotated[int, typer.Option(min=1, help=f"Number of scenarios (5 questions each), at most "
                                        f"{_MAX_SCENES}.")] = 40,
    seed: Annotated[int, typer.Option(min=0, help="Seed; the same seed gives a byte-identical file.")] = 0,
) -> None:
    """Generate a synthetic CAEQs dataset on procedurally generated houses."""
    from coneqsa.bench.checks import ArgumentError, output_file
    from coneqsa.bench.outdir import write_dataset_streamed
    from coneqsa.dataset.generator import generate_dataset

    _split(split)
    output_file(out, "--out")
    size_mb = scenes * _BYTES_PER_SCENE / 1e6
    if scenes > _MAX_SCENES:
        raise ArgumentError(f"--scenes {scenes}: at most {_MAX_SCENES} per file (that is about "
                            f"{_MAX_SCENES * _BYTES_PER_SCENE / 1e6:.0f} MB); write several files with other --seed")
    if scenes > _BIG_SCENES:
        _say(_err(), f"note: {scenes} scenarios make about {size_mb:.0f} MB and take about "
                     f"{scenes * _SECONDS_PER_SCENE / 60:.0f} min here")
    with _err().status(f"generating {scenes} scenarios", spinner="dots") if not _state.quiet else _null():
        ds = generate_dataset(split=split, n_scenes=scenes, seed=seed)
    write_dataset_streamed(ds, out)
    n_q = sum(len(s.questions) for s in ds.scenarios)
    _say(_info(), f"wrote {out}: {len(ds.scenarios)} scenarios, {n_q} questions (split {split}, seed {seed})")


@app.command()
def validate(path: Annotated[Path, typer.Argument(help="CAEQs dataset JSON file.")]) -> None:
    """Check a CAEQs dataset; exit 0 when valid (warnings on stderr), 1 with every problem listed otherwise."""
    from coneqsa.bench.checks import budget_warnings, existing_file
    from coneqsa.dataset.io import dataset_problems, load_dataset

    existing_file(path, "PATH", "CAEQs dataset file")
    with _err().status(f"checking {path}", spinner="dots") if not _state.quiet else _null():
        problems = dataset_problems(path)
        warnings = [] if problems else budget_warnings(load_dataset(path, check_scenes=False), path.parent)
    if problems:
        err = _err()
        for p in problems:
            err.print(str(p), markup=False, soft_wrap=True)
        err.print(f"{path}: {len(problems)} problem(s)", markup=False)
        raise typer.Exit(1)
    from coneqsa.interop.grounding import file_warnings

    warnings = [*warnings, *(str(w) for w in file_warnings(path))]
    for w in warnings:
        _err().print(w, markup=False, soft_wrap=True)
    _say(_out(), f"{path}: valid" + (f" ({len(warnings)} warning(s))" if warnings else ""))


@app.command()
def scene(
    out: Annotated[Path, typer.Option("--out", "-o", help="Picture to write (.png, .pdf, .svg, .jpg).")],
    seed: Annotated[int, typer.Option(min=0, help="Scene seed.")] = 0,
    spec: Annotated[Path | None, typer.Option(help="Draw this scene-spec JSON instead of generating one.")] = None,
    save_spec: Annotated[Path | None, typer.Option(help="Also write the scene spec JSON here.")] = None,
) -> None:
    """Draw a top-down picture of a generated (or hand-written) house: rooms, doors, objects."""
    from coneqsa.bench.checks import existing_file, output_file

    output_file(out, "--out", _FIGURE_SUFFIXES)
    if spec is not None:
        existing_file(spec, "--spec", "scene-spec JSON file")
    if save_spec is not None:
        output_file(save_spec, "--save-spec")
    from coneqsa.sim.scenegen import generate_scene
    from coneqsa.sim.spec import read_scene, write_scene
    from coneqsa.sim.topdown import save_scene_image

    s = read_scene(spec) if spec is not None else generate_scene(seed)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_scene_image(s, out)
    if save_spec is not None:
        save_spec.parent.mkdir(parents=True, exist_ok=True)
        write_scene(s, save_spec)
    _say(_info(), f"wrote {out} (scene {s.id}: {len(s.rooms)} rooms, {len(s.objects)} objects)")


def _load(dataset: Path | None, scenes: int):
    """The dataset at ``dataset`` with its scenes inline or, when None, the default test split in memory."""
    from coneqsa.bench.checks import existing_file
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.dataset.io import load_dataset, with_inline_scenes

    if dataset is None:
        return generate_dataset(split="test", n_scenes=scenes, seed=0)
    existing_file(dataset, "--dataset", "CAEQs dataset file")
    return with_inline_scenes(load_dataset(dataset), dataset.parent)


def _progress():
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                    console=_err(), disable=_state.quiet, transient=False)


def _workers(asked: int, jobs: int | None = None) -> int:
    from coneqsa.bench.checks import workers_for

    n, notice = workers_for(asked, jobs)
    if notice:
        _say(_err(), notice)
    return n


def _resume_hint() -> str:
    if not _state.argv:
        return "run the same command again with --resume"
    args = [a for a in _state.argv if a != "--force"]
    return shlex.join(["coneqsa", *args, *([] if "--resume" in args else ["--resume"])])


def _reference(score) -> dict:
    from coneqsa.methods import method
    from coneqsa.reference_protocol import reference_for

    return reference_for(score.results, method(score.method))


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
    return run, scores


def _print_scores(scores, fmt: Format, title: str | None = None, chance: float | None = None) -> None:
    from coneqsa.bench.tables import format_scores, print_tables

    if fmt is Format.table:
        print_tables(scores, _out(), title=title, chance=chance)
    else:
        sys.stdout.write(format_scores(scores, fmt.value))
        sys.stdout.flush()


_RESUME = typer.Option("--resume", help="Keep the finished episodes in --out that match this run; run the rest.")
_FORCE = typer.Option("--force", help="Clear the results already in --out first.")
_FORMAT = typer.Option("--format", help="How to print the scores: a table for people, or for scripts.")
_CONFIG = typer.Option("--config", help="coneqsa.toml: which reasoning roles run on models.")


def _read_config(path: Path | None):
    if path is None:
        return None
    from coneqsa.reasoning.openai.backends import read_config

    return read_config(path)


_PERCEPTION_HELP = ("Perception profile: realistic (persistent errors, room types), clean (per-view errors "
                    "only) or perfect; the oracle always sees perfectly, the floors see nothing.")


def _check_profile(name: str) -> None:
    """Fail before any work on an unknown perception profile (the error lists the known ones)."""
    from coneqsa.perception.config import AnnotatorConfig

    AnnotatorConfig.profile(name)


@app.command()
def run(
    dataset: Annotated[Path, typer.Option("--dataset", "-d", help="CAEQs dataset JSON file.")],
    method: Annotated[str, typer.Option("--method", "-m", help="Method name (see `coneqsa methods`).")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core).")] = 1,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the perception noise.")] = 0,
    resume: Annotated[bool, _RESUME] = False,
    force: Annotated[bool, _FORCE] = False,
    fmt: Annotated[Format, _FORMAT] = Format.table,
    perception: Annotated[Perception, _PERCEPTION] = Perception.realistic,
    config: Annotated[Path | None, _CONFIG] = None,
) -> None:
    """Run one method on a dataset: episode logs, per-question results and the summary."""
    from coneqsa.bench.checks import method_list
    from coneqsa.bench.outdir import OutputFolder
    from coneqsa.methods import method_names

    names = method_list(method, method_names(), "--method")
    cfg = _read_config(config)
    folder = OutputFolder.open(out, resume=resume, force=force)
    ds = _load(dataset, 0)
    run_, scores = _run_methods(ds, names, workers=workers, seed=seed, folder=folder, perception=perception.value,
                                config=cfg)
    _print_scores(scores, fmt, title=f"{', '.join(names)} on {dataset.name} (95% bootstrap CI over scenarios)")
    _say(_info(), f"wrote {out}/summary.json, questions.csv and logs/ ({run_.wall_s:.1f} s)")


@app.command()
def bench(
    dataset: Annotated[Path | None, typer.Option("--dataset", "-d",
                       help="CAEQs dataset; default: the test split (40 scenes, seed 0) generated in memory.")] = None,
    methods: Annotated[str, typer.Option(help="'all' or a comma-separated list of method names.")] = "all",
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core); results do not "
                                         "depend on it.")] = 1,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path("runs/bench"),
    seed: Annotated[int, typer.Option(min=0, help="Seed of the perception noise.")] = 0,
    scenes: Annotated[int, typer.Option(min=1, max=_MAX_SCENES, help="Scenes of the generated default split.")] = 40,
    resume: Annotated[bool, _RESUME] = False,
    force: Annotated[bool, _FORCE] = False,
    fmt: Annotated[Format, _FORMAT] = Format.table,
    protocol: Annotated[Protocol, typer.Option(help="'ours', or 'reference' to add the authors' evaluator "
                                               "(summary.json: a 'reference' object per method).")] = Protocol.ours,
    perception: Annotated[Perception, _PERCEPTION] = Perception.realistic,
    runtime: Annotated[str, typer.Option(help="embedded, or redis: lockstep over `coneqsa serve all`.")] = "embedded",
    executor: Annotated[str, typer.Option(help="local, or workers: episodes run by `coneqsa worker`.")] = "local",
    redis: Annotated[str | None, typer.Option("--redis", envvar="CONEQSA_REDIS", show_default=False,
                     help="Redis URL for --runtime redis or --executor workers.")] = None,
    config: Annotated[Path | None, _CONFIG] = None,
) -> None:
    """Reproduce the paper's Tables I and II (plus the oracle bound) with 95% bootstrap intervals."""
    from coneqsa.bench.checks import method_list
    from coneqsa.bench.outdir import OutputFolder
    from coneqsa.methods import method_names
    from coneqsa.runtime.redis.cli import bench_runner

    names = method_list(methods, method_names())
    runner = bench_runner(runtime, executor, redis)
    if executor == "workers" and (perception is not Perception.realistic or config is not None):
        raise typer.BadParameter("`coneqsa worker` runs each method by name on the symbolic backends; use "
                                 "--runtime redis or a local run", param_hint="--perception/--config")
    cfg = _read_config(config)
    folder = OutputFolder.open(out, resume=resume, force=force)
    ds = _load(dataset, scenes)
    run_, scores = _run_methods(ds, names, workers=workers, seed=seed, folder=folder,
                                reference=protocol is Protocol.reference, perception=perception.value,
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


@app.command()
def tune(
    split: Annotated[str, typer.Option(help="val or train; the test split is refused.")] = "val",
    scenes: Annotated[int, typer.Option(min=1, max=_MAX_SCENES, help="Scenes of the generated split.")] = 40,
    seed: Annotated[int, typer.Option(min=0, help="Dataset seed.")] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core).")] = 1,
    cost: Annotated[bool, typer.Option("--cost", help="Tune the cost weight w_c, the other weights fixed.")] = False,
) -> None:
    """Pick the priority weights on the validation split by grid search; prints the best weights."""
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.bench.tune import COST_GRID, GRID, tune_cost_weight, tune_weights

    if _split(split) == "test":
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


@app.command()
def methods() -> None:
    """List the named methods."""
    from coneqsa.methods import METHODS

    for m in METHODS.values():
        _say(_out(), f"{m.name:14s} {m.description}")


@app.command()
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
    output_file(out, "--out", (".gif",) if animate else _FIGURE_SUFFIXES)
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

        with _err().status(f"drawing {log.name}", spinner="dots") if not _state.quiet else _null():
            path = save_episode_figure(log, out, dataset=dataset)
    _say(_out(), f"wrote {path}")


@app.command()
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


class _null:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _globals_first(args: list[str]) -> list[str]:
    """``--quiet``/``-q``/``--debug`` anywhere before ``--`` moved to the front, where the root reads them."""
    end = args.index("--") if "--" in args else len(args)
    flags = [a for a in args[:end] if a in _GLOBAL_FLAGS]
    rest = [a for a in args[:end] if a not in _GLOBAL_FLAGS]
    return [*flags, *rest, *args[end:]]


def _usage_line(exc: Exception) -> str:
    """A click usage error as one line: what is wrong with which option, and where help is."""
    msg = " ".join(exc.format_message().split())  # type: ignore[attr-defined]
    ctx = getattr(exc, "ctx", None)
    where = f"{ctx.command_path} --help" if ctx is not None else "coneqsa --help"
    return f"error: {msg} (see {where})"


def main(argv: list[str] | None = None) -> None:
    """Entry point: run the app; our errors and usage errors become one readable line (exit 1 or 2)."""
    args = _globals_first(list(sys.argv[1:] if argv is None else argv))
    _state.argv = tuple(args)
    _state.debug = "--debug" in args[: args.index("--") if "--" in args else len(args)]
    try:
        code = app(args=args, prog_name="coneqsa", standalone_mode=False)
    except _click_exc.NoArgsIsHelpError as exc:
        typer.echo(exc.ctx.get_help() if exc.ctx is not None else "coneqsa --help")
        code = 2
    except _click_exc.ClickException as exc:
        if _state.debug:
            raise
        _say(_err(), _usage_line(exc), wrap=False)
        code = exc.exit_code
    except typer.Abort:
        code = 130
    except ValidationError as exc:
        if _state.debug:
            raise
        _err().print(str(exc), markup=False, soft_wrap=True)
        code = 1
    except ConEQsAError as exc:
        if _state.debug:
            raise
        _err().print(f"error: {exc}", markup=False, soft_wrap=True)
        code = 1
    except KeyboardInterrupt:
        _say(_err(), "interrupted")
        code = 130
    except OSError as exc:
        if _state.debug:
            raise
        where = f"{exc.filename}: " if exc.filename else ""
        _say(_err(), f"error: {where}{exc.strerror or exc}", wrap=False)
        code = 1
    except Exception as exc:  # a bug of ours: still one line, the traceback with --debug
        if _state.debug:
            raise
        _say(_err(), f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)",
             wrap=False)
        code = 1
    sys.exit(code if isinstance(code, int) else 0)


from coneqsa.cli_import import register as _register_imports  # noqa: E402, I001 (import commands)
_register_imports(app)
from coneqsa.parse_command import parse_command as _parse_command  # noqa: E402

app.command(name="parse")(_parse_command)
from coneqsa.config.cli import app as _config_app  # noqa: E402  (sub-apps register after the root app)

app.add_typer(_config_app, name="config")

from coneqsa.runtime.redis import cli as _redis_cli  # noqa: E402 - light: typer only until a command runs

for _cmd in (_redis_cli.serve, _redis_cli.live, _redis_cli.ask, _redis_cli.watch, _redis_cli.worker):
    app.command()(_cmd)


if __name__ == "__main__":
    main()
