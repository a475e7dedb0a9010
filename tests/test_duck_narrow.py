"""32-bit columns on DuckDB (crl/engine/sql.py's `Schema.narrow`): sound, and invisible in every answer.

A column is stored as INTEGER only when every value it can hold fits 32 bits. Property test: on programs
whose facts sit at the edges of 32 bits (2^31 - 1, 2^31, -2^31, -2^31 - 1) and whose rules copy, join and
compute across them, DuckDB gives the Python engine's facts and proofs of the same height without falling
back; every column marked narrow holds only values that fit (checked on the model, not on the inference);
lookups of values beyond 32 bits in a narrow table find nothing and raise nothing. Skipped without duckdb.
"""

from __future__ import annotations

import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

pytest.importorskip("duckdb")
pytest.importorskip("numpy")

import crl  # noqa: E402
from crl.engine import sql  # noqa: E402
from test_duckdb import assert_same  # noqa: E402

EDGES = [0, 1, 5, 2**31 - 1, 2**31, -(2**31), -(2**31) - 1, 2**40]
RULES = """
p(X, Y) :- e(X, Y).
p(X, Z) :- p(X, Y), e(Y, Z).
s(Y) :- f(X), Y = X + 1.
t(X, Y) :- s(X), p(X, Y).
u(X) :- p(X, _), X > 3.
c(7). c(X) :- u(X).
w(X, Y) :- c(X), e(Y, X).
"""


def program_text(edges, fs) -> str:
    facts = "".join(f"e({a}, {b}). " for a, b in edges) + "".join(f"f({x}). " for x in fs)
    return facts + RULES


@settings(max_examples=25, derandomize=True, database=None, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(EDGES), st.sampled_from(EDGES)), min_size=1, max_size=8),
       st.lists(st.sampled_from(EDGES[:7]), min_size=1, max_size=3))
def test_narrow_columns_answer_as_python_and_hold_only_32_bit_values(edges, fs):
    text = program_text(edges, fs)
    note(text)
    program = crl.parse(text, "narrow.crl")
    model = assert_same(program, "duckdb")
    assert all(engine == "duckdb" and "raised" not in why for _, engine, why in model.engines), model.engines
    narrow = sql.column_types(program).narrow
    for pred in program.arities:
        for row in model.facts(pred):
            for p, value in enumerate(row):
                if narrow[pred][p]:
                    assert -(2**31) <= value < 2**31, (pred, row)
    assert not model.contains("p", (2**40 + 1, 0)) and not model.contains("p", (0, -(2**31) - 2))
    assert model.matching(crl.parse(f"g :- p({2**35}, Y).").rules[0].body[0]) == []


def test_what_is_narrow():
    small = crl.parse("e(1, 2). e(2, 3). p(X, Y) :- e(X, Y). p(X, Z) :- p(X, Y), e(Y, Z).")
    assert sql.column_types(small).narrow == {"e": [True, True], "p": [True, True]}
    big = crl.parse(f"e(1, {2**31}). p(X, Y) :- e(X, Y). p(X, Z) :- p(X, Y), e(Y, Z).")
    assert sql.column_types(big).narrow == {"e": [True, False], "p": [True, False]}
    computed = crl.parse("n(1). m(Y) :- n(X), Y = X + 1. k(X, s) :- n(X).")
    assert sql.column_types(computed).narrow == {"n": [True], "m": [False], "k": [True, False]}
    widened = crl.parse(f"n(1). n({-(2**31) - 1}) :- n(1). c(X) :- n(X).")
    assert sql.column_types(widened).narrow == {"n": [False], "c": [False]}


def test_arithmetic_past_32_bits_on_narrow_columns_stays_in_duckdb():
    program = crl.parse(f"n({2**31 - 1}). n(-5). m(Y) :- n(X), Y = X + 1. d(Y) :- n(X), Y = X * X. "
                        "g(Y) :- n(X), Y = -X.")
    model = assert_same(program, "duckdb")
    assert (2**31,) in model.facts("m") and ((2**31 - 1) ** 2,) in model.facts("d")
    assert all("raised" not in why for _, _, why in model.engines), model.engines


def test_show_sql_says_how_each_column_is_stored(tmp_path, capsys):
    from crl import cli

    world = tmp_path / "tc.crl"
    world.write_text("edge(1, 3000000000).\nedge(2, 3).\n"
                     "path(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), edge(Y, Z).\n", encoding="utf-8")
    assert cli.main(["show", "sql", str(world)]) == 0
    tables = [line for line in capsys.readouterr().out.splitlines() if "columns" in line]
    assert tables == ["-- t1: path/2, columns c0 int INTEGER, c1 int BIGINT"]
