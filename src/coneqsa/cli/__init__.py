"""The ``coneqsa`` command line: generate and validate CAEQs data, draw scenes, run and score methods.

This module holds the app, its global options and ``main``; each group of commands lives in a module of
its own (``dataset``, ``importers``, ``habitat``, ``parse``, ``bench``, ``compare``, ``figures``) as plain
functions registered here in the order ``coneqsa --help`` lists them. Heavy imports happen inside each command so that
``coneqsa --help`` stays instant. Paths and options are checked before any work starts, and every error
of our own or of the option parser prints as one line naming the option and what to do (``--debug``
shows the traceback); bad datasets list every problem.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from coneqsa.cli import bench, compare, dataset, figures, habitat, importers, parse, web
from coneqsa.cli import methods as _methods_cli
from coneqsa.cli.console import STATE as _state
from coneqsa.cli.console import err as _err
from coneqsa.cli.console import say as _say
from coneqsa.cli.options import SPLITS
from coneqsa.config.cli import app as _config_app
from coneqsa.errors import ConEQsAError, ValidationError
from coneqsa.runtime.redis import cli as _redis_cli  # light: typer only until a command runs

try:  # typer >= 0.20 vendors click
    from typer._click import exceptions as _click_exc
except ImportError:  # pragma: no cover - older typer depends on click itself
    import click.exceptions as _click_exc  # type: ignore[no-redef]

__all__ = ["SPLITS", "app", "main"]

app = typer.Typer(
    name="coneqsa",
    help="Embodied Questions Answering: the ConEQsA framework and the CAEQs benchmark, offline by default.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

_GLOBAL_FLAGS = ("--quiet", "-q", "--debug")


@app.callback()
def _root(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks on errors (anywhere on the line).")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", "-q", help="Print only results and errors (anywhere on the "
                                        "line).")] = False,
) -> None:
    _state.debug, _state.quiet = _state.debug or debug, _state.quiet or quiet


#: Every command of the root app in the order of ``coneqsa --help``, with its name where the function's differs.
_COMMANDS = (
    (None, dataset.generate), (None, dataset.validate), (None, figures.scene),
    (None, bench.run), (None, bench.bench), (None, compare.compare), (None, bench.tune),
    (None, figures.show), (None, figures.report),
    ("import-caeqs", importers.import_caeqs_cmd), ("import-explore-eqa", importers.import_explore_eqa_cmd),
    ("export-habitat", habitat.export_habitat), ("parse", parse.parse_command),
)
for _name, _cmd in _COMMANDS:
    app.command(_name)(_cmd)
app.add_typer(_methods_cli.app, name="methods")
app.add_typer(_config_app, name="config")
for _cmd in (_redis_cli.serve, _redis_cli.live, _redis_cli.ask, _redis_cli.watch, _redis_cli.worker, web.console):
    app.command()(_cmd)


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
