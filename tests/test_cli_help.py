"""``--help`` renders for every command and subcommand of ``coneqsa``: the tree is walked, so a new command
is covered without touching this file (help text is rich markup, and a stray ``[/x]`` once crashed five)."""

from __future__ import annotations

import pytest
import typer

from coneqsa.cli import app, main


def _paths(group, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """The name path of every command under ``group``, groups included (``()`` is the root); a group is
    what has subcommands (typer's own group class is not click's ``Group`` in every typer version)."""
    out = [prefix]
    for name, cmd in sorted(group.commands.items()):
        if getattr(cmd, "commands", None):
            out += _paths(cmd, (*prefix, name))
        else:
            out.append((*prefix, name))
    return out


PATHS = _paths(typer.main.get_command(app))


def test_the_walk_finds_the_commands_and_the_subcommands():
    assert {("serve",), ("live",), ("ask",), ("watch",), ("worker",), ("bench",), ("config", "check")} <= set(PATHS)


@pytest.mark.parametrize("path", PATHS, ids=lambda p: " ".join(p) or "(root)")
def test_help_renders(path, capsys):
    with pytest.raises(SystemExit) as done:
        main([*path, "--help"])
    out, err = capsys.readouterr()
    assert done.value.code == 0, err
    assert "Usage" in out and "error" not in err, err
