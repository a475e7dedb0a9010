"""The plain-rules reader (crl/syntax/plain.py) against the lark parser: the same nodes, spans and texts, or nothing.

The reader exists so that the shipped dynamics and plain worlds (rules and a map) are not parsed by
lark on every run; whatever it returns must be exactly what lark's parse returns (`_lark_parse`:
`parse_text` with the reader switched off), down to each node's span and each rule's text,
since spans reach error messages and proofs. Checked on every shipped rule file and on generated
texts, some of which the reader must refuse (facts, strings, parentheses, odd tokens, errors).
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from crl import grid
from crl.errors import CrlError, Source, Span
from crl.program.program import DYNAMICS_NAME, _dynamics_items
from crl.syntax import parse
from crl.syntax.parse import parse_text
from crl.syntax.plain import parse_plain

SHIPPED = sorted((Path(__file__).resolve().parents[1] / "crl").rglob("*.crl"))


def difference(a, b, path: str = "module") -> str | None:
    """Where two parse results differ, fields that equality ignores (spans, texts) included; None if nowhere."""
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} vs {type(b).__name__}"
    if isinstance(a, Span):
        same = (a.source.name, a.source.text) == (b.source.name, b.source.text) and (a.line, a.col, a.end_line, a.end_col) == (b.line, b.col, b.end_line, b.end_col)
        return None if same else f"{path}: {a} vs {b}"
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            found = difference(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
            if found:
                return found
        return None
    if isinstance(a, tuple):
        if len(a) != len(b):
            return f"{path}: {len(a)} vs {len(b)} items"
        return next((d for i, (x, y) in enumerate(zip(a, b)) if (d := difference(x, y, f"{path}[{i}]"))), None)
    return None if a == b and type(a) is type(b) else f"{path}: {a!r} vs {b!r}"


def _lark_parse(text: str, source: Source):
    original = parse.parse_plain
    parse.parse_plain = lambda text, source: None
    try:
        return parse_text(text, source)
    finally:
        parse.parse_plain = original


def agrees(text: str) -> bool:
    """Assert the reader's module is lark's (or that it refused, and `parse_text` is lark's); whether it read the text."""
    source = Source("t.crl", text)
    fast = parse_plain(text, source)
    try:
        slow = _lark_parse(text, source)
    except CrlError:
        assert fast is None, f"the reader accepted text the parser rejects: {text!r}"
        return False
    found = difference(parse_text(text, source), slow)
    assert found is None, f"parse_text: {found} in {text!r}"
    if fast is None:
        return False
    found = difference(fast, slow)
    assert found is None, f"{found} in {text!r}"
    return True


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_every_shipped_file_reads_the_same_or_is_left_to_lark(path):
    agrees(path.read_text(encoding="utf-8"))


@pytest.mark.parametrize("parts", [c for k in (1, 2) for c in itertools.combinations(grid.DYNAMICS_PARTS, k)])
def test_the_shipped_dynamics_are_read_without_lark_and_the_same(parts):
    assert agrees(grid.dynamics_source(parts))


def test_the_dynamics_every_world_gets_are_lark_s_parse():
    text = grid.dynamics_source()
    assert difference(tuple(_dynamics_items()), _lark_parse(text, Source(DYNAMICS_NAME, text)).items) is None


def test_a_generated_maze_is_read_without_lark():
    import gridgen

    assert agrees(gridgen.to_crl(gridgen.maze_map(21, 2, 3), "generated"))


VARIABLES = st.sampled_from(["X", "Y", "Y2", "_", "_Q", "M"])
OPERATORS = st.sampled_from(["+", "-", "*", "mod", "band", "bor", "bxor", "bshl", "bshr"])
PRIMARIES = st.one_of(VARIABLES, st.sampled_from(["a", "b_1", "up"]), st.integers(0, 10**6).map(str))
GAPS = st.sampled_from(["", " ", "  ", "\t", "\n", " % a comment\n", "\n\n   "])


@st.composite
def terms(draw) -> str:
    parts = [draw(PRIMARIES)]
    for _ in range(draw(st.integers(0, 4))):
        parts += [draw(GAPS) or " ", draw(OPERATORS), draw(GAPS) or " ", draw(PRIMARIES)]
    return "".join(parts)


@st.composite
def atoms(draw) -> str:
    name = draw(st.sampled_from(["p", "reached", "q2", "at"]))
    args = draw(st.lists(terms(), max_size=3))
    return name + (f"({draw(GAPS)}" + f"{draw(GAPS)},{draw(GAPS)}".join(args) + f"{draw(GAPS)})" if args else "")


@st.composite
def literals(draw) -> str:
    kind = draw(st.integers(0, 2))
    if kind == 0:
        return draw(atoms())
    if kind == 1:
        return f"not{draw(GAPS) or ' '}{draw(atoms())}"
    return f"{draw(terms())}{draw(GAPS)}{draw(st.sampled_from(['=', '!=', '<', '<=', '>', '>=']))}{draw(GAPS)}{draw(terms())}"


MAPS = st.sampled_from(["#S.G#", "\n#S.G#\n", "  \n#S\n.G\n", "S.aA\n\n#G", "", " p(1).\n% q\n", "#S\tG  "])


@st.composite
def plain_rules(draw) -> str:
    rules = []
    for _ in range(draw(st.integers(1, 4))):
        if draw(st.integers(0, 4)) == 0:
            rules.append(draw(GAPS) + "grid" + draw(st.sampled_from(["", " ", "\t"])) + "{" + draw(MAPS) + "}")
            continue
        body = f",{draw(GAPS)}".join(draw(st.lists(literals(), min_size=1, max_size=4)))
        rules.append(f"{draw(GAPS)}{draw(atoms())}{draw(GAPS)}:-{draw(GAPS)}{body}{draw(GAPS)}.")
    return draw(GAPS).join(rules) + draw(GAPS)


@pytest.mark.parametrize("operators", [1, 100, 101, 1000, 20000])
def test_a_long_expression_is_read_the_same_or_left_to_lark_which_may_refuse_it(operators):
    text = "p(Y) :- q(X), Y = X" + " + X" * operators + ".\n"
    assert agrees(text) == (operators <= 100)


@given(plain_rules())
def test_generated_plain_rules_are_read_the_same(text):
    assert agrees(text)


# Bits of text outside the reader's language, or outside crl's: spliced into plain rules, each
# must leave the reader refusing, or reading exactly what the parser reads.
ODD = ["p(1).", 'p("a") :- q.', "(X)", "-X", "X / 2", "?- p.", "#include \"a.crl\"", "/* c */", "// c\n",
       "not", "mod", "p()", "X = Y = Z", ":-", ".", ",", "X(Y)", "q :- X.", "1a", "é", "\"", "grid { S }", "(N < 2)",
       "grid {", "}", "grid", "mygrid {S}", "grid {\nS\n}", "legend \"~\" lava.", "one_of { a }", "\r\n"]


@given(plain_rules(), st.sampled_from(ODD), st.data())
def test_text_outside_plain_rules_is_refused_or_read_the_same(text, odd, data):
    at = data.draw(st.integers(0, len(text)))
    agrees(text[:at] + odd + text[at:])


def test_planning_a_maze_imports_neither_lark_nor_typing_nor_heapq(tmp_path):
    # Start-up is part of every run's cost: the plain reader is there so that a world of rules and a map
    # needs no lark, and typing and heapq (which only lark's path uses) are kept out of the modules a run imports.
    import subprocess
    import sys

    world = tmp_path / "w.crl"
    world.write_text("grid {\n#####\n#S.G#\n#####\n}\n", encoding="utf-8")
    code = ("import sys; from crl import api; api.plan(api.load(sys.argv[1])); "
            "print(sorted(m for m in ('lark', 'typing', 'heapq') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code, str(world)], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
