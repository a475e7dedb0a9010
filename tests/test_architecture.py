"""The house rules, enforced: dependencies point one way, and the checker stands alone.

errors <- syntax <- program <- engine <- proof <- planning <- api <- cli, with grid below
program and beside planning, and output (writing files and stdout) just above errors; the
collector's pause (crl/collector.py) sits beside errors, at the bottom, for the two layers
that build tuples in bulk (grid, program's fact files, engine, proof for extraction and proof.json, planning for a plan's search and replay); the checker imports nothing from crl but itself; export (proof.json
to Coq) reads proofs with the checker's schema and uses nothing of the engine; the CLI reaches everything through
the api.
"""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "crl"

ALLOWED = {
    "errors": set(),
    "collector": set(),
    "output": {"errors"},
    "syntax": {"errors"},
    "grid": {"errors", "collector"},
    "program": {"errors", "collector", "syntax", "grid"},
    "engine": {"errors", "collector", "syntax", "program"},
    "proof": {"errors", "collector", "syntax", "program", "engine"},
    "planning": {"errors", "collector", "syntax", "program", "engine", "proof", "grid", "checker", "output"},
    "checker": set(),
    "envs": {"errors", "syntax", "program", "engine", "proof", "planning", "checker", "output"},
    "export": {"errors", "checker"},
    "api": {"errors", "collector", "syntax", "program", "engine", "proof", "planning", "grid", "checker", "output", "envs",
            "export"},
    "cli": {"errors", "api"},
    "__init__": {"api", "errors"},
}


def _room(path: Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _crl_imports(source: str) -> list[tuple[int, str]]:
    tree = ast.parse(source)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                found.append((node.lineno, "crl.<relative>"))
            elif node.module:
                found.append((node.lineno, node.module))
                if node.module == "crl":
                    found += [(node.lineno, f"crl.{alias.name}") for alias in node.names]
    return found


FILES = sorted(ROOT.rglob("*.py"))


def violations(room: str, source: str, name: str = "<source>") -> list[str]:
    """Each import in `source` (a module of `room`) that the arrows forbid, as `name:line: ...`."""
    allowed = ALLOWED[room] | {room}
    found = []
    for line, module in _crl_imports(source):
        if module == "crl.<relative>":
            found.append(f"{name}:{line}: a relative import; name the module")
        elif module.startswith("crl.") and not (module == "crl.__version__" and room != "cli"):
            target = module.split(".")[1]
            if target not in allowed:
                found.append(f"{name}:{line}: {room} must not import crl.{target}")
    return found


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_dependencies_point_one_way(path):
    assert violations(_room(path), path.read_text(encoding="utf-8"), str(path.relative_to(ROOT))) == []


@pytest.mark.parametrize("path", sorted((ROOT / "checker").rglob("*.py")), ids=lambda p: p.name)
def test_checker_uses_only_the_standard_library(path):
    for line, module in _crl_imports(path.read_text(encoding="utf-8")):
        top = module.split(".")[0]
        if module.startswith("crl.checker") or module == "crl.<relative>":
            continue
        assert top in sys.stdlib_module_names, f"crl/checker/{path.name}:{line} imports {module}"
        assert top != "crl", f"crl/checker/{path.name}:{line} imports {module}"


def test_the_enforcer_can_fail():
    bad = "import json\nfrom crl.engine import evaluate\nimport numpy\n"
    modules = [m for _, m in _crl_imports(bad)]
    assert "crl.engine" in modules and "numpy" in modules
    assert "numpy" not in sys.stdlib_module_names
    assert violations("cli", bad, "cli.py") == ["cli.py:2: cli must not import crl.engine"]
    assert violations("api", bad, "api.py") == []
    assert violations("syntax", "from crl import planning\n", "s.py") == ["s.py:1: syntax must not import crl.planning"]
    assert violations("cli", "from crl import api, __version__\nimport crl.errors\n", "cli.py") == \
        ["cli.py:1: cli must not import crl.__version__"]
    assert violations("engine", "from . import joins\n", "e.py") == ["e.py:1: a relative import; name the module"]
    assert violations("engine", "from crl import collector\n", "e.py") == []
    assert violations("collector", "from crl.errors import Span\n", "c.py") == ["c.py:1: collector must not import crl.errors"]
    assert violations("checker", "from crl import collector\n", "k.py") == ["k.py:1: checker must not import crl.collector"]


ARCHITECTURE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"
_NAMED = re.compile(r"\b(?:crl|grammars|tests)/[\w/.-]*[\w/]")


def test_the_architecture_map_names_only_paths_that_exist():
    text = ARCHITECTURE.read_text(encoding="utf-8")
    named = set(_NAMED.findall(text))
    assert len(named) > 30
    missing = sorted(path for path in named if not (ROOT.parent / path).exists())
    assert missing == []


def test_the_architecture_map_has_a_row_for_every_room():
    text = ARCHITECTURE.read_text(encoding="utf-8")
    rooms = {p.name + "/" if p.is_dir() else p.name for p in ROOT.iterdir()
             if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py" and p.stem != "__init__")}
    assert sorted(room for room in rooms if f"| `crl/{room}` |" not in text) == []


# The optional engines' packages, and the one module of the engine layer that may import each (crl[duckdb]).
OPTIONAL = {"duckdb": "engine/duck.py", "numpy": "engine/duck.py"}


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_optional_engines_are_imported_in_one_place(path):
    rel = str(path.relative_to(ROOT))
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module] if isinstance(node, ast.ImportFrom) and node.module and not node.level else []
        for name in names:
            top = name.split(".")[0]
            assert top not in OPTIONAL or OPTIONAL[top] == rel, f"crl/{rel} imports {name}"
