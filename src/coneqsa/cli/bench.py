"""``coneqsa run``, ``bench`` and ``tune``: run and score methods (built-in, a plugin's, or a method file).

``bench`` and ``run`` write each episode as it finishes, so that Ctrl-C keeps them and ``--resume`` ends
the run with the bytes an uninterrupted one writes. Plain functions, registered on the app by
``coneqsa.cli``; heavy imports stay inside them.
"""

from __future__ import annotations

import gc
import shlex
import sys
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
    AGENTS,
    CONFIG,
    ENV,
    FORCE,
    FORMAT,
    MAX_FALLBACK_RATE,
    MAX_SCENES,
    PERCEPTION,
    RESUME,
    VOCABULARY,
    EnvKind,
    Format,
    Perception,
    Protocol,
    check_split,
    read_config,
    with_environment,
)
from coneqsa.cli.options import workers as _workers

__all__ = ["bench", "run", "tune"]

METHOD_FILE = typer.Option("--method-file", help="A method file (TOML; `coneqsa methods show NAME --toml` prints one "
                           "to start from); may be given several times.", show_default=False)


def _load(dataset: Path | None, scenes: int, workers: int = 1, vocabulary=None):
    """The dataset at ``dataset`` with its scenes inline or, when None, the default test split in memory
    (its houses built over ``workers`` processes); its scenes' categories are ``vocabulary``'s."""
    from coneqsa.bench.checks import existing_file, workers_for
    from coneqsa.dataset.generator import generate_dataset
    from coneqsa.dataset.io import load_dataset, with_inline_scenes

    if dataset is None:
        return generate_dataset(split="test", n_scenes=scenes, seed=0, workers=workers_for(workers)[0],
                                vocabulary=vocabulary)
    existing_file(dataset, "--dataset", "CAEQs dataset file")
    return with_inline_scenes(load_dataset(dataset, vocabulary=vocabulary), dataset.parent, vocabulary)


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
    """The command line again with ``--resume``; a URL's password shown as ``***`` (then said so)."""
    from coneqsa.runtime.redis import redact

    if not _state.argv:
        return "run the same command again with --resume"
    args = [a for a in _state.argv if a != "--force"]
    shown = [_hidden(a, redact) for a in args]
    hint = shlex.join(["coneqsa", *shown, *([] if "--resume" in args else ["--resume"])])
    if shown != args:
        hint += "  (the password is shown as ***: type it in, or set CONEQSA_REDIS and leave --redis out)"
    return hint


def _hidden(arg: str, redact) -> str:
    """A command-line word with the password of any URL in it (``URL`` or ``--opt=URL``) redacted."""
    if "://" not in arg:
        return arg
    name, eq, value = arg.partition("=") if arg.startswith("--") else ("", "", arg)
    return f"{name}{eq}{redact(value)}"


def _reference(score, methods: dict) -> dict:
    from coneqsa.reference_protocol import reference_for

    return reference_for(score.results, methods[score.method])


def _methods(text: str | None, files: list[Path] | None, option: str = "--methods") -> list:
    """The methods a command runs: names, method files in the list, and ``--method-file`` files, resolved
    (every implementation loaded, every parameter checked) before any work."""
    from coneqsa.bench.checks import ArgumentError, method_list, resolve_methods
    from coneqsa.methods import METHODS, method_names

    refs = method_list(text, method_names(), option, every=list(METHODS)) if text else []
    refs += [str(f) for f in files or ()]
    if not refs:
        raise ArgumentError(f"{option}: no method given")
    return resolve_methods(refs, option)


def _teamed(methods: list, robots: int) -> list:
    """``methods`` run by teams of ``robots`` (1: as they are, single agents)."""
    return [m.with_robots(robots) for m in methods]


def _profile(cfg, perception: Perception | None) -> str:
    """The run's perception profile from --perception and the config's ``annotator.profile``; a conflict is
    refused here, before the output folder is touched."""
    from coneqsa.runtime.stack import run_profile

    return run_profile(cfg, perception.value if perception is not None else None)


def _configs(methods: list, perception: str) -> list:
    """The resolved ``methods`` for a run of ``perception``: another profile than the default is fixed into
    each, so that --resume never mixes profiles."""
    return [m if perception == "realistic" else m.with_perception(perception) for m in methods]


def _run_methods(ds, methods: list, *, workers: int, seed: int, folder, reference: bool = False,
                 perception: str = "realistic", runner=None, config=None, paired_base: str | None = None,
                 vocabulary=None):
    """Run the resolved ``methods`` on ``ds`` into the checked ``folder``, streaming each episode; score the
    run. Ctrl-C keeps every finished episode, says how to resume and exits 130."""
    from coneqsa.bench.checks import check_team_poses
    from coneqsa.bench.runner import run_episodes
    from coneqsa.bench.tables import direct_threshold, score_run, write_outputs

    check_team_poses(ds, max(m.robots for m in methods))
    configs = _configs(methods, perception)
    names = [m.name for m in configs]
    out, resume = folder.path, folder.resume
    total = len(names) * len(ds.scenarios)
    workers = _workers(workers, total)
    finished = folder.begin(ds, configs, seed, config, vocabulary=vocabulary)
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
    failed = [e for e in run.episodes if e.failure is not None]
    scored = [n for n in names if not any(e.method == n for e in failed)]
    scores = score_run(run, scored, tau_direct={m.name: direct_threshold(m) for m in configs})
    by_name = {m.name: m for m in configs}
    ref = {s.method: _reference(s, by_name) for s in scores} if reference else None
    write_outputs(run, scores, out, logs=False, reference=ref, paired_base=paired_base)
    folder.finish()
    if failed:
        _report_failures(failed, names, len(ds.scenarios), out)
    return run, scores


def _report_failures(failed: list, names: list[str], n_scenarios: int, out: Path) -> None:
    """One line per method whose episodes failed (a plugin raised): how many, the first reason; those
    methods are left out of the tables, their other episodes are kept in ``out``. Exits 1 at the end."""
    for name in names:
        mine = [e for e in failed if e.method == name]
        if mine:
            _say(_err(), f"error: {name}: {len(mine)} of {n_scenarios} episodes failed, not scored "
                         f"(first, {mine[0].scenario}: {mine[0].failure}); the others are kept in {out}", wrap=False)


def _bench_runner(runtime: str, executor: str, redis: str | None):
    """The episode runner ``coneqsa bench`` uses: None (local, embedded), lockstep or workers over Redis."""
    from coneqsa.bench.checks import ArgumentError

    if runtime not in ("embedded", "redis"):
        raise ArgumentError(f"--runtime {runtime}: use embedded or redis")
    if executor not in ("local", "workers"):
        raise ArgumentError(f"--executor {executor}: use local or workers")
    if runtime == "redis" and executor == "workers":
        raise ArgumentError("--executor workers runs episodes embedded; use --runtime redis or --executor workers")
    if (runtime == "redis" or executor == "workers") and redis is None:
        raise ArgumentError(f"--runtime {runtime} --executor {executor}: needs --redis URL (or CONEQSA_REDIS)")
    if runtime == "redis":
        from coneqsa.bench.redis_runners import lockstep_runner

        return lockstep_runner(redis)
    if executor == "workers":
        from coneqsa.bench.redis_runners import workers_runner

        return workers_runner(redis)
    return None


def _fallback_rate_needs_config(max_rate: float | None, config: Path | None) -> None:
    if max_rate is not None and config is None:
        from coneqsa.bench.checks import ArgumentError

        raise ArgumentError("--max-fallback-rate: without --config no role runs on a model; pass a config whose "
                            "roles use models, or leave the option out")


def _report_fallbacks(run_, names: list[str], cfg, max_rate: float | None) -> None:
    """A warning on stderr (shown even with --quiet) when model calls fell back; an error (exit 1) when more
    of them did than ``max_rate``. Nothing when no role ran on a model (nor any work without a config)."""
    if cfg is None:
        return
    from coneqsa.bench.model_calls import fallback_count, model_call_summary

    count = fallback_count(model_call_summary(run_, names))
    if count is None:
        return
    if count.fallbacks:
        _say(_err(), f"warning: {count.line()}; see model_calls in summary.json", wrap=False)
    count.check(max_rate)


CALIBRATION = typer.Option("--calibration", help="Also print each method's calibration: ECE, Brier score and its "
                           "direct answers' accuracy against tau_direct (summary.json always has it).")


def _print_scores(scores, fmt: Format, title: str | None = None, chance: float | None = None,
                  paired_base: str | None = None, calibration: bool = False) -> None:
    from coneqsa.bench.tables import calibration_table, format_scores, print_tables

    if fmt is Format.table:
        print_tables(scores, _out(), title=title, chance=chance, paired_base=paired_base)
        if calibration:
            _out().print(calibration_table(scores))
    else:
        sys.stdout.write(format_scores(scores, fmt.value, calibration=calibration))
        sys.stdout.flush()


def run(
    dataset: Annotated[Path, typer.Option("--dataset", "-d", help="CAEQs dataset JSON file.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    method: Annotated[str | None, typer.Option("--method", "-m", help="Method name (see `coneqsa methods`) or a "
                                               "method file (*.toml).", show_default=False)] = None,
    method_file: Annotated[list[Path] | None, METHOD_FILE] = None,
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core).")] = 1,
    seed: Annotated[int, typer.Option(min=0, help="Seed of the perception noise.")] = 0,
    resume: Annotated[bool, RESUME] = False,
    force: Annotated[bool, FORCE] = False,
    fmt: Annotated[Format, FORMAT] = Format.table,
    perception: Annotated[Perception | None, PERCEPTION] = None,
    config: Annotated[Path | None, CONFIG] = None,
    max_fallback_rate: Annotated[float | None, MAX_FALLBACK_RATE] = None,
    calibration: Annotated[bool, CALIBRATION] = False,
    vocabulary: Annotated[Path | None, VOCABULARY] = None,
    agents: Annotated[str, AGENTS] = "1",
) -> None:
    """Run a method on a dataset: episode logs, per-question results and the summary."""
    from coneqsa.bench.outdir import OutputFolder
    from coneqsa.bench.team import parse_agents
    from coneqsa.catalog import load_vocabulary

    vocab = load_vocabulary(vocabulary)
    (team,) = parse_agents(agents, many=False)
    chosen = _teamed(_methods(method, method_file, "--method"), team)
    _fallback_rate_needs_config(max_fallback_rate, config)
    cfg = read_config(config)
    profile = _profile(cfg, perception)
    folder = OutputFolder.open(out, resume=resume, force=force)
    ds = _load(dataset, 0, vocabulary=vocab)
    run_, scores = _run_methods(ds, chosen, workers=workers, seed=seed, folder=folder, perception=profile,
                                config=cfg, vocabulary=vocab)
    names = ", ".join(m.name for m in chosen)
    _print_scores(scores, fmt, title=f"{names} on {dataset.name} (95% bootstrap CI over scenarios)",
                  calibration=calibration)
    _say(_info(), f"wrote {out}/summary.json, questions.csv and logs/ ({run_.wall_s:.1f} s)")
    _report_fallbacks(run_, [m.name for m in chosen], cfg, max_fallback_rate)
    _exit_if_failed(run_)


def bench(
    dataset: Annotated[Path | None, typer.Option("--dataset", "-d",
                       help="CAEQs dataset; default: the test split (40 scenes, seed 0) generated in memory.")] = None,
    methods: Annotated[str, typer.Option(help="'all' (the built-in methods), or a comma-separated list of method "
                                         "names (a plugin's too) and method files (*.toml).")] = "all",
    method_file: Annotated[list[Path] | None, METHOD_FILE] = None,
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
    env: Annotated[EnvKind | None, ENV] = None,
    paired_base: Annotated[str | None, typer.Option("--paired-base", show_default=False,
                           help="The method every other method of the run is paired with in paired.json (and "
                           "a last table); default: Table II's bases, coneqsa and coneqsa-paper-weights.")] = None,
    max_fallback_rate: Annotated[float | None, MAX_FALLBACK_RATE] = None,
    calibration: Annotated[bool, CALIBRATION] = False,
    vocabulary: Annotated[Path | None, VOCABULARY] = None,
    agents: Annotated[str, typer.Option("--agents", help="Robots in the team, 1 to 8, or several sizes (1,2,3): each "
                      "size is a bench of its own under --out/agents-N, then the team table compares each with one "
                      "robot. With a team, 'all' methods means coneqsa, team-nearest, team-independent.")] = "1",
) -> None:
    """Reproduce the paper's Tables I and II (plus the oracle bound) with 95% bootstrap intervals."""
    from coneqsa.bench.checks import workers_for
    from coneqsa.bench.team import parse_agents
    from coneqsa.catalog import load_vocabulary
    from coneqsa.dataset.generator import generate_dataset

    vocab = load_vocabulary(vocabulary)
    sizes = parse_agents(agents)
    checked = []

    def check() -> None:
        from coneqsa.bench.checks import ArgumentError
        from coneqsa.bench.outdir import OutputFolder
        from coneqsa.methods import TEAM

        if max(sizes) > 1 and methods == "all" and not method_file:  # a team: the team's baselines
            names = _methods(",".join(TEAM), None)
        else:
            names = _methods(methods if methods != "all" or not method_file else None, method_file)
        teams = {n: _teamed(names, n) for n in sizes}  # a method that cannot be a team fails here
        alone = sorted({m.name for ms in teams.values() for m in ms if m.separate_robots})
        if runtime == "redis" and alone:
            raise ArgumentError(f"--runtime redis: {', '.join(alone)} (robots that share nothing) runs embedded; "
                                "leave it out of --methods or run without --runtime redis")
        if paired_base is not None and paired_base not in [m.name for m in names]:
            raise ArgumentError(f"--paired-base {paired_base!r}: not among the methods of this run "
                                f"({', '.join(m.name for m in names)}); add it to --methods")
        _fallback_rate_needs_config(max_fallback_rate, config)
        runner = _bench_runner(runtime, executor, redis)
        if executor == "workers" and config is not None:
            raise typer.BadParameter("`coneqsa worker` runs the symbolic backends; use --runtime redis or a local "
                                     "run", param_hint="--config")
        cfg = with_environment(read_config(config), env)
        profile = _profile(cfg, perception)
        folders = {n: OutputFolder.open(out if len(sizes) == 1 else out / f"agents-{n}", resume=resume, force=force)
                   for n in sizes}
        checked.append((teams, runner, cfg, profile, folders))
        _load_episode_code()

    # The options are checked (and the episode code loaded) while the default split's houses are built in
    # worker processes; a given dataset is read after the checks. No garbage collection meanwhile: its
    # full passes over the modules being loaded cost about 0.2 s, and those modules are frozen out of the
    # collector's reach once loaded (``_load_episode_code``).
    gc.disable()
    try:
        if dataset is None:
            ds = generate_dataset(split="test", n_scenes=scenes, seed=0, workers=workers_for(workers)[0],
                                  meanwhile=check, vocabulary=vocab)
        else:
            check()
            ds = _load(dataset, scenes, workers, vocab)
    finally:
        gc.enable()
    teams, runner, cfg, profile, folders = checked[0]
    if len(sizes) > 1:
        _team_bench(ds, teams, folders, out, workers=workers, seed=seed, perception=profile, runner=runner,
                    config=cfg, vocabulary=vocab, fmt=fmt)
        return
    names, folder = teams[sizes[0]], folders[sizes[0]]
    run_, scores = _run_methods(ds, names, workers=workers, seed=seed, folder=folder,
                                reference=protocol is Protocol.reference, perception=profile,
                                runner=runner, config=cfg, paired_base=paired_base, vocabulary=vocab)
    from coneqsa.bench.tables import chance_accuracy

    _print_scores(scores, fmt, chance=chance_accuracy(ds), paired_base=paired_base, calibration=calibration)
    if protocol is Protocol.reference and fmt is Format.table:
        from coneqsa.reference_protocol import reference_table

        by_name = {m.name: m for m in names}
        _out().print(reference_table({s.method: _reference(s, by_name) for s in scores}))
    n_ep = len(run_.episodes)
    steps = sum(e.steps for e in run_.episodes)
    cpu = sum(e.wall_s for e in run_.episodes)
    info = _info()
    _say(info, f"{n_ep} episodes, {steps} steps in {run_.wall_s:.1f} s wall on {run_.workers} worker(s)")
    _say(info, f"{cpu / max(n_ep, 1):.3f} s per episode, {1000 * cpu / max(steps, 1):.2f} ms per step")
    _say(info, f"wrote {out}/: summary.json, intervals.json, paired.json, questions.csv, logs/")
    _report_fallbacks(run_, [m.name for m in names], cfg, max_fallback_rate)
    _exit_if_failed(run_)


def _team_bench(ds, teams: dict, folders: dict, out: Path, *, workers: int, seed: int, perception: str, runner,
                config, vocabulary, fmt: Format) -> None:
    """Each team size as a bench of its own (``out/agents-N``), then the team table against one robot, printed
    and written to ``out/team.json``."""
    from coneqsa.bench.outdir import atomic_write_text
    from coneqsa.bench.team import team_json, team_rows, team_table

    runs = {}
    for n, names in teams.items():
        _say(_info(), f"team of {n}: {', '.join(m.name for m in names)} into {folders[n].path}")
        runs[n], _ = _run_methods(ds, names, workers=workers, seed=seed, folder=folders[n], perception=perception,
                                  runner=runner, config=config, vocabulary=vocabulary)
    rows = team_rows(runs, [m.name for m in next(iter(teams.values()))])
    atomic_write_text(out / "team.json", team_json(rows))
    if fmt is Format.json:
        sys.stdout.write(team_json(rows))
    else:
        for table in team_table(rows, f"Team on {len(ds.scenarios)} scenes"):
            _out().print(table)
    wall = sum(r.wall_s for r in runs.values())
    _say(_info(), f"{sum(len(r.episodes) for r in runs.values())} episodes in {wall:.1f} s wall; wrote "
                  f"{out}/team.json and agents-N/ (each a bench folder)")
    for r in runs.values():
        _exit_if_failed(r)


def _exit_if_failed(run) -> None:
    """Exit 1 when an episode failed (``_report_failures`` said which), after everything else is written."""
    if any(e.failure is not None for e in run.episodes):
        raise typer.Exit(1)


def tune(
    split: Annotated[str, typer.Option(help="val or train; the test split is refused.")] = "val",
    scenes: Annotated[int, typer.Option(min=1, max=MAX_SCENES, help="Scenes of the generated split.")] = 40,
    seed: Annotated[int, typer.Option(min=0, help="Dataset seed.")] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core).")] = 1,
    cost: Annotated[bool, typer.Option("--cost", help="Tune the cost weight w_c, the other weights fixed.")] = False,
    write_method: Annotated[Path | None, typer.Option("--write-method", help="Write the winner as a method file "
                            "(the method with the tuned weights) for `bench --methods FILE` or `run --method FILE`.",
                            show_default=False)] = None,
    method: Annotated[str, typer.Option("--method", "-m", help="The method whose priority weights are tuned: a name "
                                        "or a method file (its pool must be priority-like).")] = "coneqsa",
) -> None:
    """Pick the priority weights on the validation split by grid search; prints the best weights."""
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.bench.tune import COST_GRID, GRID, best_method, tune_cost_weight, tune_weights

    if check_split(split) == "test":
        raise ArgumentError("--split test: weights are never chosen on the test split; use --split val")
    if write_method is not None and write_method.suffix != ".toml":
        raise ArgumentError(f"--write-method {write_method}: a method file ends in .toml")
    base = _methods(method, None, "--method")[0]
    if "w_u" not in base.spec.pool.params():
        raise ArgumentError(f"--method {method}: its pool {base.spec.pool.use!r} has no priority weights to tune")

    def written(weights: dict[str, float]) -> None:
        if write_method is None:
            return
        from coneqsa.bench.outdir import atomic_write_text

        atomic_write_text(write_method, best_method(weights, split, base).to_toml())
        _say(_info(), f"wrote {write_method}: run it with `coneqsa bench --methods {write_method}`", wrap=False)
    workers = _workers(workers, scenes)
    if cost:
        best_c, rows = tune_cost_weight(split=split, n_scenes=scenes, seed=seed, workers=workers,
                                        on_candidate=lambda line: _say(_out(), line), base=base)
        for row in rows[:5]:
            _say(_out(), row)
        _say(_out(), f"best cost weight w_c = {best_c} (of {len(COST_GRID)} candidates)")
        written({"w_c": best_c})
        return
    n = len(GRID["w_u"]) * len(GRID["w_s"]) * len(GRID["w_r"])
    with _progress() as bar:
        task = bar.add_task("candidates", total=n)

        def seen(line: str) -> None:
            bar.console.print(line, markup=False)
            bar.advance(task)

        best, table = tune_weights(split=split, n_scenes=scenes, seed=seed, workers=workers, on_candidate=seen,
                                   base=base)
    for row in table[:5]:
        _say(_out(), row)
    _say(_out(), f"best weights (w_u, w_s, w_r, w_d) = {best}")
    written(dict(zip(("w_u", "w_s", "w_r", "w_d"), best, strict=True)))
