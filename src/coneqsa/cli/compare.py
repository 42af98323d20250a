"""``coneqsa compare A B``: two methods, run now or read from bench/run folders, paired on the same dataset
and seeds (``coneqsa.bench.compare`` does the statistics; this module resolves the arguments and runs)."""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated

import typer

from coneqsa.cli.console import out as _out
from coneqsa.cli.console import progress as _progress
from coneqsa.cli.console import say as _say
from coneqsa.cli.options import CONFIG, MAX_SCENES, PERCEPTION, Perception, read_config
from coneqsa.cli.options import workers as _workers

__all__ = ["compare", "resolve_method"]

_SIDE_HELP = ("a method name (run now), a bench or run output folder holding one method, or FOLDER:METHOD to "
              "pick one method out of a folder")


def resolve_method(text: str):
    """The method a compare argument names (a built-in or plugin method, or a method file ``*.toml``),
    resolved, or None when it names none (it is then read as a folder): the one place that knows what a
    method argument is."""
    from coneqsa.methods import is_method_file, method_names, resolve

    return resolve(text) if text in method_names() or is_method_file(text) else None


@dataclass(frozen=True, slots=True)
class _Arg:
    """A side as given: ``text``; ``folder`` None for a method run now, else the folder and maybe a method."""

    text: str
    method: str | None
    folder: Path | None = None


def _side_arg(text: str, which: str) -> _Arg:
    """A method name first (so a folder named like a method is written ``./NAME``), then FOLDER:METHOD,
    then a folder; anything else is a one-line error."""
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.methods import method_names

    if resolve_method(text) is not None:
        return _Arg(text, text)
    head, colon, tail = text.rpartition(":")
    if colon and head and tail and "/" not in tail and Path(head).is_dir():
        return _Arg(text, tail, Path(head))
    if Path(text).is_dir():
        return _Arg(text, None, Path(text))
    raise ArgumentError(f"{which} {text!r}: neither a method (known: {', '.join(method_names())}) nor an output "
                        "folder (no such folder); give " + _SIDE_HELP)


def _folder_side(arg: _Arg, which: str, run):
    """The ``Side`` of a folder argument: the folder's only method, or the one named after the colon."""
    from coneqsa.bench.checks import ArgumentError
    from coneqsa.bench.compare import Side

    held = run.methods
    if arg.method is None:
        if len(held) != 1:
            raise ArgumentError(f"{which} {arg.text}: holds {len(held)} methods ({', '.join(held) or 'none'}); "
                                f"pick one with {arg.text}:METHOD")
        name = held[0]
    elif arg.method not in held:
        raise ArgumentError(f"{which} {arg.text}: {arg.folder} holds no method {arg.method!r}; it holds "
                            f"{', '.join(held) or 'none'}")
    else:
        name = arg.method
    return Side(arg.text, name, f"{arg.folder}, seed {run.seed}", run.dataset_digest, (run.seed,),
                run.results[name], run.config_digest)


def _seeds_for(seeds: str | None, folders: list) -> tuple[int, ...]:
    """The seeds to run: ``--seeds``, else a folder side's seed, else 0 (as ``bench --seed``)."""
    from coneqsa.bench.compare import parse_seeds

    if seeds is not None:
        return parse_seeds(seeds)
    return (folders[0].seed,) if folders else (0,)


def _run_now(names: list[str], ds, seeds: tuple[int, ...], *, workers: int, perception: str, config):
    """Each method of ``names`` on every scenario of ``ds`` for every seed: its per-question results, seeds
    one after the other (``run_episodes``, the bench's runner)."""
    from coneqsa.bench.runner import run_episodes
    from coneqsa.cli.bench import _configs

    resolved = {n: resolve_method(n) for n in names}
    configs = _configs(list(resolved.values()), perception)
    total = len(names) * len(ds.scenarios) * len(seeds)
    workers = _workers(workers, len(names) * len(ds.scenarios))
    results: dict[str, list] = {n: [] for n in names}
    with _progress() as bar:
        task = bar.add_task("episodes", total=total)
        for seed in seeds:
            run = run_episodes(ds, configs, workers=workers, seed=seed, perception=perception, config=config,
                               on_done=lambda _ep: bar.advance(task))
            for n in names:
                results[n].extend(r for e in run.by_method(resolved[n].name) for r in e.question_results())
    return {n: tuple(rs) for n, rs in results.items()}


def compare(
    a: Annotated[str, typer.Argument(metavar="A", show_default=False, help="The base side: " + _SIDE_HELP + ".")],
    b: Annotated[str, typer.Argument(metavar="B", show_default=False, help="The other side, compared with A; "
                                     "differences are B minus A.")],
    dataset: Annotated[Path | None, typer.Option("--dataset", "-d", show_default=False,
                       help="CAEQs dataset for the methods run now; default: a folder side's dataset.json, "
                       "else the generated test split (--scenes).")] = None,
    scenes: Annotated[int, typer.Option(min=1, max=MAX_SCENES, help="Scenes of the generated default split.")] = 40,
    seeds: Annotated[str | None, typer.Option("--seeds", show_default=False,
                     help="Run seeds (perception noise), e.g. 0-4 or 0,2,5; episodes are scenario x seed. Default: "
                     "a folder side's seed, else 0. Folders must have been run with these seeds.")] = None,
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (at most one per core).")] = 1,
    perception: Annotated[Perception | None, PERCEPTION] = None,
    config: Annotated[Path | None, CONFIG] = None,
    resamples: Annotated[int, typer.Option(min=1, help="Bootstrap resamples (the bench's: 1000).")] = 1000,
    bootstrap_seed: Annotated[int, typer.Option(min=0, help="Seed of the bootstrap (the bench's: 0).")] = 0,
    json_out: Annotated[Path | None, typer.Option("--json", show_default=False,
                        help="Also write the comparison as JSON to this file.")] = None,
) -> None:
    """Compare two methods on the same dataset and seeds: B minus A on Acc, DAR, DAR@arrival, NS and the NUWL
    readings, paired-bootstrap 95% intervals, a verdict per metric, per-scenario wins and losses.

    A side is a method name (run now), a bench/run folder of one method (runs/a), or FOLDER:METHOD (runs/b:coneqsa).

    A bare method name is always the method: write ./NAME for a folder of that name.

    Methods run now use --dataset, else a folder side's dataset.json, else the generated test split (--scenes).

    The bootstrap resamples scenarios, the same for A and B, each with all its seeds; one seed: as paired.json.

    Sides run on another dataset or with other seeds are refused.
    """
    from coneqsa.bench.checks import ArgumentError, output_file
    from coneqsa.bench.compare import ComparisonError, Side, check_comparable, comparison_json, comparison_tables
    from coneqsa.bench.compare import compare as compare_sides
    from coneqsa.bench.outdir import atomic_write_text, config_digest, dataset_digest, read_run_folder

    if json_out is not None:
        output_file(json_out, "--json", (".json",))
    args = [_side_arg(a, "A"), _side_arg(b, "B")]
    runs = {arg.folder: read_run_folder(arg.folder) for arg in args if arg.folder is not None}
    folders = list(runs.values())
    run_seeds = _seeds_for(seeds, folders)
    sides = [None if arg.folder is None else _folder_side(arg, w, runs[arg.folder])
             for arg, w in zip(args, "AB", strict=True)]
    names = list(dict.fromkeys(arg.text for arg in args if arg.folder is None))
    if not names:
        given = [o for o, v in (("--dataset", dataset), ("--perception", perception), ("--config", config)) if v]
        if given:
            raise ArgumentError(f"{given[0]}: A and B are both folders, nothing runs now; drop {given[0]}")
        for side in sides:
            if seeds is not None and sorted(side.seeds) != sorted(run_seeds):
                raise ComparisonError(f"--seeds {seeds}: {side.label} was run with seed {side.seeds[0]} only")
        check_comparable(*sides)
    else:
        from coneqsa.cli.bench import _load, _profile

        cfg = read_config(config)
        profile = _profile(cfg, perception)
        source = dataset if dataset is not None else (folders[0].path / "dataset.json" if folders else None)
        if dataset is None and source is not None and not source.is_file():
            raise ArgumentError(f"{folders[0].path}: has no dataset.json to run {names[0]} on; pass --dataset")
        ds = _load(source, scenes, workers)
        where = f"run now, {'seed' if len(run_seeds) == 1 else 'seeds'} {','.join(map(str, run_seeds))}"
        sides = [s if s is not None else Side(arg.text, arg.text, where, dataset_digest(ds), run_seeds, (),
                                             config_digest(cfg))
                 for s, arg in zip(sides, args, strict=True)]
        check_comparable(*sides)  # before any episode runs
        results = _run_now(names, ds, run_seeds, workers=workers, perception=profile, config=cfg)
        sides = [s if arg.folder is not None else replace(s, results=results[arg.text])
                 for s, arg in zip(sides, args, strict=True)]
    side_a, side_b = sides
    result = compare_sides(side_a, side_b, n_resamples=resamples, seed=bootstrap_seed)
    console = _out()
    for table in comparison_tables(result):
        console.print(table)
    _say(console, f"{result.n_scenarios} scenarios x {len(result.seeds)} seed(s) = {result.n_episodes} episodes and "
         f"{result.n_questions} questions per side (dataset {side_a.dataset_digest}); bootstrap: {resamples} "
         f"resamples of scenarios (seeds together), seed {bootstrap_seed}")
    if json_out is not None:
        atomic_write_text(json_out, json.dumps(comparison_json(result), indent=2) + "\n")
        _say(console, f"wrote {json_out}")
