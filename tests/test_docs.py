"""The examples in the docs and docstrings run, and print what they say."""

from __future__ import annotations

import doctest
import importlib
import pkgutil
from pathlib import Path

import pytest

import crl

ROOT = Path(__file__).resolve().parents[1]
MODULES = sorted(m.name for m in pkgutil.walk_packages(crl.__path__, "crl.") if not m.name.endswith("__main__"))


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # examples that write files write them here
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0


def test_api_document_examples(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # its examples write small files
    result = doctest.testfile(str(ROOT / "docs" / "api.md"), module_relative=False, optionflags=doctest.ELLIPSIS)
    assert result.failed == 0 and result.attempted > 20


def _console_examples(doc: Path):
    """The `$ command` lines of a document's console blocks, with the output written under each.

    crl blocks whose first line is `% NAME.crl` are files the commands use; `$ cat FILE` writes FILE
    from the text under it.
    """
    import re

    files, commands = {}, []
    for lang, body in re.findall(r"^```(\w*)[^\n]*\n(.*?)^```", doc.read_text(), re.S | re.M):
        if lang == "crl":
            first = body.split("\n", 1)[0]
            if (m := re.match(r"% (\S+\.crl)$", first)):
                files[m.group(1)] = body
        elif lang == "console":
            lines = body.split("\n")
            starts = [i for i, line in enumerate(lines) if line.startswith("$ ")]
            for k, i in enumerate(starts):
                end = starts[k + 1] if k + 1 < len(starts) else len(lines)
                commands.append((lines[i][2:], "\n".join(lines[i + 1:end]).rstrip("\n")))
    return files, commands


def test_language_document_examples(tmp_path):
    import os
    import re
    import subprocess
    import sys

    files, commands = _console_examples(ROOT / "docs" / "language.md")
    for name, body in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(body)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    mismatches = []
    for command, expected in commands:
        if (m := re.fullmatch(r"cat (\S+)", command)):
            (tmp_path / m.group(1)).parent.mkdir(parents=True, exist_ok=True)
            (tmp_path / m.group(1)).write_text(expected + "\n")
        got = subprocess.run(["bash", "-c", "{ " + command + "\n} 2>&1"], cwd=tmp_path, env=env,
                             capture_output=True, text=True).stdout.rstrip("\n")
        if got != expected:
            mismatches.append(f"$ {command}\n--- documented\n{expected}\n--- printed\n{got}")
    assert len(commands) > 40
    assert not mismatches, "\n\n".join(mismatches)
