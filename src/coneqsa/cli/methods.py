"""``coneqsa methods``: the methods this installation knows (built-in and plugins'), and any one as a file.

``coneqsa methods`` lists them with where each comes from; ``coneqsa methods show NAME --toml`` prints a
method (or checks a method file) normalized, every role and parameter written out, ready to copy and
edit; ``coneqsa methods implementations`` lists what each module role can use.
"""

from __future__ import annotations

from typing import Annotated

import typer

from coneqsa.cli.console import out as _out
from coneqsa.cli.console import say as _say

__all__ = ["app"]

app = typer.Typer(help="The methods you can run: built-in, from installed plugins, or your own method files.",
                  invoke_without_command=True, no_args_is_help=False, add_completion=False)


@app.callback()
def _list(ctx: typer.Context) -> None:
    """List every method with where it comes from (without a subcommand)."""
    if ctx.invoked_subcommand is not None:
        return
    from coneqsa.methods import Registry

    reg = Registry.installed()
    width = max((len(n) for n in reg.methods()), default=10)
    for name, spec in reg.methods().items():
        origin = reg.origin_of(name)
        where = "" if origin == "built-in" else f"  [{origin}]"
        _say(_out(), f"{name:{width}s}  {spec.description}{where}", wrap=False)


@app.command("show")
def show(
    name: Annotated[str, typer.Argument(help="A method name, or a method file (*.toml) to check.")],
    toml: Annotated[bool, typer.Option("--toml", help="Print it as a method file (the default: a summary).")] = False,
) -> None:
    """One method, normalized: which implementation plays each role, with every parameter."""
    from coneqsa.methods import ROLES, resolve

    m = resolve(name)
    if toml:
        _out().print(m.spec.to_toml(), markup=False, soft_wrap=True, end="")
        return
    console = _out()
    console.print(f"{m.name}: {m.description}", markup=False, soft_wrap=True)
    if m.bound:
        console.print("  a bound: it reads ground truth (reported apart, never as a method)", markup=False)
    agent = m.spec.agent.model_dump()
    if isinstance(agent["recalibration"], dict):  # the method's own curves: which kinds, not every number
        agent["recalibration"] = f"own curves ({', '.join(agent['recalibration'])}; --toml prints them)"
    console.print("  agent: " + ", ".join(f"{k}={v}" for k, v in agent.items()), markup=False, soft_wrap=True)
    for role in ROLES:
        comp = m.spec.component(role)
        impl = m.implementation(role)
        params = ", ".join(f"{k}={v}" for k, v in comp.params().items())
        origin = "" if impl.builtin else f"  [{impl.origin}]"
        console.print(f"  {role}: {comp.use}{origin}" + (f" ({params})" if params else ""), markup=False,
                      soft_wrap=True)


@app.command("implementations")
def implementations() -> None:
    """What each module role can use: the built-in names and the installed plugins'."""
    from coneqsa.methods import ROLES, Registry

    reg = Registry.installed()
    for role in ROLES:
        _say(_out(), f"{role}: {', '.join(reg.names(role))}", wrap=False)
