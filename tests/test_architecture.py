"""The house rules, enforced: dependencies point one way, and the checker stands alone.

errors <- syntax <- program <- engine <- proof <- planning <- api <- cli, with grid below
program and beside planning; the checker imports nothing from crl but itself; export (proof.json to Coq) reads
proofs with the checker's schema and uses nothing of the engine.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "crl"

ALLOWED = {
    "errors": set(),
    "syntax": {"errors"},
    "grid": {"errors"},
    "program": {"errors", "syntax", "grid"},
    "engine": {"errors", "syntax", "program"},
    "proof": {"errors", "syntax", "program", "engine"},
    "planning": {"errors", "syntax", "program", "engine", "proof", "grid", "checker"},
    "checker": set(),
    "export": {"errors", "checker"},
    "api": {"errors", "syntax", "program", "engine", "proof", "planning", "grid", "checker", "export"},
    "cli": {"errors", "syntax", "program", "engine", "proof", "planning", "grid", "checker", "export", "api"},
    "__init__": {"api", "errors"},
}


def _room(path: Path) -> str:
    rel = path.relative_to(ROOT)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _crl_imports(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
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


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_dependencies_point_one_way(path):
    room = _room(path)
    allowed = ALLOWED[room] | {room}
    for line, module in _crl_imports(path):
        if module.startswith("crl.") and module != "crl.__version__":
            target = module.split(".")[1]
            assert target in allowed, f"{path.relative_to(ROOT)}:{line}: {room} must not import crl.{target}"


@pytest.mark.parametrize("path", sorted((ROOT / "checker").rglob("*.py")), ids=lambda p: p.name)
def test_checker_uses_only_the_standard_library(path):
    for line, module in _crl_imports(path):
        top = module.split(".")[0]
        if module.startswith("crl.checker") or module == "crl.<relative>":
            continue
        assert top in sys.stdlib_module_names, f"crl/checker/{path.name}:{line} imports {module}"
        assert top != "crl", f"crl/checker/{path.name}:{line} imports {module}"


def test_the_enforcer_can_fail(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text("from crl.engine import evaluate\nimport numpy\n")
    modules = [m for _, m in _crl_imports(bad)]
    assert "crl.engine" in modules and "numpy" in modules
    assert "numpy" not in sys.stdlib_module_names
