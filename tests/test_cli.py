"""The command line's contract with its user: one table of exit codes followed by every command,
every output that cannot be written reported as such, and no option silently ignored."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from crl import cli

ROOT = Path(__file__).resolve().parents[1]
GRAPH = ROOT / "examples" / "graph.crl"
WORLDS = ROOT / "worlds"


def crl(*args, cwd=None, **kwargs) -> subprocess.CompletedProcess:
    """The installed command, in its own process (as a user runs it)."""
    return subprocess.run([sys.executable, "-m", "crl.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, **kwargs)


def test_the_readme_and_help_give_the_exit_codes_of_the_code():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    table = {int(code): meaning.strip() for code, meaning in re.findall(r"^\| (\d+) \| (.+) \|$", section, re.M)}
    assert table == cli.EXIT_CODES
    help_text = cli.build_parser().format_help()
    listed = dict(re.findall(r"^  (\d+) +(.+)$", help_text.split("exit codes:", 1)[1], re.M))
    assert {int(code): meaning for code, meaning in listed.items()} == cli.EXIT_CODES


@pytest.mark.parametrize("args", [
    ["prove", "path(d, a)", GRAPH],
    ["explain", GRAPH, "--goal", "path(d, a)"],
    ["plan", WORLDS / "unsolvable.crl"],
    ["compare", WORLDS / "unsolvable.crl", "--episodes", "5", "--seeds", "1"],
    ["explain", WORLDS / "unsolvable.crl"],
])
def test_a_no_is_exit_1_in_every_command(args, capsys):
    assert cli.main([str(a) for a in args]) == 1
    assert "Traceback" not in capsys.readouterr().err
