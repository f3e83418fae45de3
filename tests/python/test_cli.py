"""The ``egohumanoid`` command line imports only the module of the command that runs: ``--help`` and
``GROUP --help`` list every command from COMMANDS alone, ``CMD --help`` shows that command's own
arguments, and a command whose module is missing says so."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from egohumanoid import cli


@pytest.mark.parametrize(
    "argv,expected",
    [
        ([], None),
        (["--help"], None),
        (["-v"], None),
        (["nosuch"], None),
        (["bench"], None),
        (["bench", "nosuch"], None),
        (["run"], (None, "run")),
        (["-vv", "run", "--policy", "x"], (None, "run")),
        (["bench", "eval", "--json"], ("bench", "eval")),
        (["eval", "--out", "d"], (None, "eval")),
        (["-v", "align", "actions", "f.hdf5"], ("align", "actions")),
    ],
)
def test_the_command_is_found_in_argv(argv, expected):
    assert cli.selected_command(argv) == expected


def _help(argv: list[str]) -> tuple[str, list[str]]:
    """The help text of ``egohumanoid ARGV`` and the COMMANDS modules it imported (fresh interpreter)."""
    code = (
        "import contextlib, io, json, sys\n"
        "from egohumanoid import cli\n"
        "out = io.StringIO()\n"
        "with contextlib.redirect_stdout(out):\n"
        "    try:\n"
        f"        cli.main({argv!r})\n"
        "    except SystemExit:\n"
        "        pass\n"
        "mods = sorted({m for m, _ in cli.COMMANDS.values()} & set(sys.modules))\n"
        "print(json.dumps([out.getvalue(), mods]))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    text, mods = json.loads(r.stdout.strip().splitlines()[-1])
    return text, mods


def test_help_lists_every_command_and_imports_none():
    text, mods = _help(["--help"])
    assert mods == []
    for (group, name), (_, help_) in cli.COMMANDS.items():
        if group is None:
            assert name in text and help_.split()[0] in text, name
    for group in cli.GROUP_HELP:
        assert group in text


def test_group_help_lists_its_commands_and_imports_none():
    text, mods = _help(["bench", "--help"])
    assert mods == []
    for (group, name), (_, help_) in cli.COMMANDS.items():
        if group == "bench":
            assert name in text and help_.split()[0] in text, name


def test_command_help_shows_its_arguments_and_imports_only_its_module():
    text, mods = _help(["run", "--help"])
    assert mods == ["egohumanoid.deploy.run_cli"]
    assert "--robot" in text and "--policy" in text


def test_a_command_whose_module_is_missing_says_so(monkeypatch, capsys):
    monkeypatch.setitem(cli.COMMANDS, (None, "ghost"), ("egohumanoid.no_such_module", "a command without its module"))
    assert cli.main(["ghost", "anything"]) == 2
    assert "command not available in this build (egohumanoid.no_such_module is missing)" in capsys.readouterr().err
