"""The DuckDB engine and `auto` (crl/engine/duck.py) against the Python engine, and every proof they give checked.

Property tests: on the differential suite's generated programs (tests/strategies.py) and on the conformance suite,
`engine="duckdb"` and `engine="auto"` (its thresholds lowered so that strata move to DuckDB mid-way) give the
Python engine's model, or the same error; every derived fact's proof checks with the independent checker and has
the height of the Python engine's proof (both are of least height). Hand-written cases pin crl's semantics where
SQL would differ: `1` against `"1"`, 64-bit overflow, truncating division, shift counts, symbols in arithmetic.
Plans have the Python engine's length. Skipped without duckdb (the extra crl[duckdb]).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st

pytest.importorskip("duckdb")
pytest.importorskip("numpy")

import crl  # noqa: E402
import strategies  # noqa: E402
from crl.engine import duck  # noqa: E402
from crl.syntax.nodes import format_fact  # noqa: E402
import test_conformance  # noqa: E402
from test_conformance import CrlEvaluator, _uses_lowercase_variables  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def outcome(program, engine: str, proofs: bool = True):
    """The model, or the code of the error evaluation raised."""
    try:
        return crl.evaluate(program, engine=engine, proofs=proofs)
    except crl.CrlError as exc:
        return exc.code


def assert_same(program, engine: str, *, proofs: bool = True, heights: bool = True):
    expected = outcome(program, "python", proofs)
    got = outcome(program, engine, proofs)
    if isinstance(expected, str) or isinstance(got, str):
        assert got == expected
        return got
    for pred in program.arities:
        assert got.facts(pred) == expected.facts(pred), (engine, pred)
    if proofs and heights:
        for pred in sorted(program.derived()):
            for args in sorted(got.facts(pred), key=repr)[:40]:
                fact = format_fact(pred, args)
                proof = got.proof(fact)
                result = crl.check(proof.to_json())
                assert result.valid, (fact, result.message)
                assert proof.height == expected.proof(fact).height, fact
    return got


@pytest.fixture
def eager(monkeypatch):
    """`auto` moving a stratum to DuckDB after any iteration that derives a fact."""
    monkeypatch.setattr(duck, "AUTO_DELTA", 1)


@settings(max_examples=25)
@given(strategies.programs())
def test_duckdb_equals_python_on_generated_programs(pair):
    _, text = pair
    note(text)
    program = crl.parse(text, "generated.crl")
    model = assert_same(program, "duckdb")
    if not isinstance(model, str):
        note(model.engines)
    assert_same(program, "duckdb", proofs=False)


@settings(max_examples=15)
@given(strategies.programs())
def test_auto_equals_python_on_generated_programs(pair):
    _, text = pair
    note(text)
    old = duck.AUTO_DELTA
    duck.AUTO_DELTA = 1
    try:
        assert_same(crl.parse(text, "generated.crl"), "auto")
    finally:
        duck.AUTO_DELTA = old


class _Engine(CrlEvaluator):
    def __init__(self, lowercase_variables: bool, engine: str):
        super().__init__(lowercase_variables)
        self.engine = engine

    def evaluate(self, program):
        text = "\n".join(test_conformance.crl_rule(rule, self.lowercase_variables)
                         for rule in program.rules)
        crl_program = crl.parse(text, source="conformance.crl")
        for pred, rows in program.facts.items():
            crl_program.add_facts(pred, rows)
        return crl_program


# The cases test_conformance.py collected (discovering the suite again would cost as much as running it).
# Left out: the two hmmer cases (100k facts, deep recursion), each about 220 s wall (at load 4) on DuckDB's
# driven loop against 40 s in Python; test_conformance.py runs them on the Python engine, and `auto`
# keeps such strata in Python (docs/performance.md, DuckDB).
_SLOW_ON_DUCKDB = ("souffle_hmmer_CPtrLoad", "souffle_hmmer_CPtrStore")
_CASES = [param for mark in test_conformance.test_conformance.pytestmark if mark.name == "parametrize"
          for param in mark.args[1] if not any(param_mark.name == "xfail" for param_mark in param.marks)
          and param.values[0].name not in _SLOW_ON_DUCKDB]


# The programs this test process has compared: the cases of one file share their program and differ only in what
# they expect, which this test does not read (it compares whole models with the Python engine's).
_COMPARED: set[tuple] = set()


@pytest.mark.parametrize("case", _CASES)
def test_conformance_suite_on_duckdb(case):
    case = test_conformance.load(case)
    if case.expect_error is not None:
        return  # refused while parsing or checking, before any engine runs
    key = test_conformance.program_key(case.program, _uses_lowercase_variables(case))
    if key in _COMPARED:
        return
    program = _Engine(_uses_lowercase_variables(case), "duckdb").evaluate(case.program)
    assert_same(program, "duckdb", heights=False)
    assert_same(program, "duckdb", proofs=False)
    _COMPARED.add(key)


def test_strata_really_run_on_duckdb_and_proofs_check(eager):
    program = crl.parse("""
        edge(1, 2). edge(2, 3). edge(3, 4). edge(4, 1). edge(4, 5). label(1, a). label(5, "1"). bad(L) :- label(5, L).
        path(X, Y) :- edge(X, Y).
        path(X, Z) :- path(X, Y), edge(Y, Z).
        named(X, L) :- path(X, Y), label(Y, L).
        good(X) :- named(X, L), not bad(L).
        """)
    model = assert_same(program, "duckdb")
    assert [engine for _, engine, _ in model.engines] == ["duckdb", "duckdb"]
    assert model.facts("good") == {(1,), (2,), (3,), (4,)}
    auto = assert_same(program, "auto")
    assert any("moved to duckdb" in why for _, _, why in auto.engines), auto.engines


def test_one_and_the_symbol_one_stay_different():
    program = crl.parse('a(1). a(2). b("1"). b(2). same(X) :- a(X), b(X). other(X) :- b(X), not a(X).')
    model = assert_same(program, "duckdb")
    assert model.facts("same") == {(2,)} and model.facts("other") == {("1",)}


def test_a_symbol_and_an_integer_column_never_join():
    program = crl.parse('n(0). n(1). s(a). s(b). j(X) :- n(X), s(X). k(X, Y) :- n(X), s(Y), X != Y.')
    model = assert_same(program, "duckdb")
    assert model.facts("j") == set() and len(model.facts("k")) == 4
    assert [engine for _, engine, _ in model.engines] == ["duckdb"]


def test_64_bit_overflow_goes_on_in_python_with_the_exact_answer():
    program = crl.parse("n(1). n(Y) :- n(X), X < 9000000000000000000, Y = X * 3.")
    model = assert_same(program, "duckdb")
    assert max(model.facts("n"))[0] == 3**40
    assert "DuckDB raised" in model.engines[0][2]


def test_division_and_mod_truncate_toward_zero():
    program = crl.parse("v(-7). v(7). w(2). w(-2). q(X, Y, Q, R) :- v(X), w(Y), Q = X / Y, R = X mod Y. "
                        "s(X, A, B) :- v(X), A = X bshr 1, B = X band 3.")
    model = assert_same(program, "duckdb")
    assert (-7, 2, -3, -1) in model.facts("q") and (7, -2, -3, 1) in model.facts("q")
    assert [engine for _, engine, _ in model.engines] == ["duckdb"]


@pytest.mark.parametrize("rule, code", [
    ("p(Z) :- v(X), Z = X bshl 64.", "arithmetic_error"),
    ("p(Z) :- v(X), Z = X / 0.", "division_by_zero"),
    ("p(Z) :- s(X), Z = X + 1.", "type_error"),
    ("p(X) :- s(X), X < 3.", "type_error"),
])
def test_errors_are_crls(rule, code):
    program = crl.parse(f"v(1). s(a). {rule}")
    assert outcome(program, "duckdb") == outcome(program, "python") == code


@pytest.mark.parametrize("world", ["paper.crl", "maze.crl", "lava.crl"])
def test_plans_have_the_same_length(world):
    program = crl.load(ROOT / "worlds" / world)
    python, duckdb = crl.plan(program), crl.plan(program, engine="duckdb")
    assert duckdb.length == python.length and duckdb.solvable == python.solvable
    if duckdb.proof is not None:
        assert crl.check(duckdb.proof.to_json()).valid


def test_cli_engine_option(tmp_path, capsys):
    from crl.cli import main

    path = tmp_path / "p.crl"
    path.write_text("e(1,2). e(2,3). p(X,Y) :- e(X,Y). p(X,Z) :- p(X,Y), e(Y,Z).\n")
    out = tmp_path / "proof.json"
    assert main(["prove", "p(1,3)", str(path), "--engine", "duckdb", "-o", str(out)]) == 0
    assert main(["check", str(out)]) == 0
    assert main(["run", str(path), "--engine", "duckdb"]) == 0
    assert "p(1,3)." in capsys.readouterr().out
    assert main(["show", "sql", str(path)]) == 0
    assert "ANTI JOIN" in capsys.readouterr().out
    assert main(["show", "strata", "--engine", "duckdb", str(path)]) == 0
    assert "stratum 0: duckdb: engine duckdb" in capsys.readouterr().out


def test_without_duckdb_the_error_says_what_to_install(tmp_path, capsys, monkeypatch):
    from crl.cli import main

    monkeypatch.setattr(duck, "available", lambda: False)
    path = tmp_path / "p.crl"
    path.write_text("e(1,2). p(X) :- e(X, _).\n")
    assert main(["run", str(path), "--engine", "duckdb"]) == 2
    assert "install crl[duckdb]" in capsys.readouterr().err
    assert crl.evaluate(crl.parse("e(1,2). p(X) :- e(X, _)."), engine="auto").engines[0][1] == "python"


# Programs whose columns mix integers and symbols, `1` beside `"1"`, integers near and past 2^62 and 2^63:
# the Python engine is the reference; DuckDB must give its model (or fall back to Python, never a wrong answer).
_SMALL = [0, 1, 2, -3, "a", "b", "1", "2"]
_MIXED_RULES = [
    "p(X, Y) :- e(X, Y).",
    "p(X, Z) :- p(X, Y), e(Y, Z).",
    "p(X, Z) :- e(X, Y), p(Y, Z).",
    "q(X) :- p(X, Y), f(Y).",
    "q(X) :- f(X), X = 1.",
    'q(X) :- f(X), X != "1".',
    "r(X) :- f(X), not q(X).",
    "r(X) :- e(X, Y), not p(Y, Y).",
    "t(X, 1) :- f(X).",
    't(X, "1") :- f(X), e(X, _).',
    "t(Y, X) :- t(X, Y), n(Y).",
    "w(Y) :- n(X), Y = X + 1, Y < 4611686018427387910.",
    "m(X) :- w(X).",
    "m(X) :- f(X), not w(X).",
    "s(X) :- e(X, X).",
    "s(X) :- n(X), f(X).",
]


def _value(v) -> str:
    return f'"{v}"' if isinstance(v, str) else str(v)


@st.composite
def mixed_programs(draw):
    # mostly small integers and symbols; now and then an integer at 2^62 or past 64 bits, which keeps a column
    # that also holds symbols (or the 64-bit one) in Python
    values = st.sampled_from(_SMALL * 8 + [2**62 - 1, 2**62, 2**63 - 1, 2**70])
    facts = [f"e({_value(a)}, {_value(b)})." for a, b in draw(st.lists(st.tuples(values, values), min_size=1,
                                                                       max_size=12))]
    facts += [f"f({_value(a)})." for a in draw(st.lists(values, min_size=1, max_size=5))]
    facts += [f"n({a})." for a in draw(st.lists(st.sampled_from([0, 5, 2**62 - 1, 2**62 - 5]), min_size=1,
                                                 max_size=3))]
    rules = draw(st.lists(st.sampled_from(_MIXED_RULES), min_size=1, max_size=8, unique=True))
    # every predicate used is defined: the first rule of each used head is always there
    used = {name for rule in rules for name in ("p", "q", "t", "w") if f"{name}(" in rule.split(":-")[1]}
    rules += [next(r for r in _MIXED_RULES if r.startswith(name + "(")) for name in sorted(used)]
    return "\n".join(facts + sorted(set(rules), key=_MIXED_RULES.index))


def test_mixed_columns_run_on_duckdb_with_pythons_answers():
    seen = []  # per program: (strata on duckdb, strata)

    @settings(max_examples=30, derandomize=True, database=None, deadline=None)
    @given(mixed_programs())
    def check(text):
        note(text)
        program = crl.parse(text, "mixed.crl")
        model = assert_same(program, "duckdb")
        assert_same(program, "duckdb", proofs=False)
        if not isinstance(model, str):
            seen.append((sum(engine == "duckdb" for _, engine, _ in model.engines), len(model.engines)))

    check()
    on_duckdb, strata = map(sum, zip(*seen))
    # Before mixed columns were supported most of these strata stayed in Python; the rest (arithmetic beside
    # a symbol, integers past 64 bits or at 2^62 beside symbols) still do. This fails if everything falls back.
    assert on_duckdb / strata >= 0.6, (on_duckdb, strata)


def _closure(edges) -> set:
    """Transitive closure by a plain breadth-first search from every node (the reference)."""
    succ: dict = {}
    for a, b in edges:
        succ.setdefault(a, set()).add(b)
    out = set()
    for start in succ:
        seen, todo = set(), [start]
        while todo:
            for nxt in succ.get(todo.pop(), ()):
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        out |= {(start, b) for b in seen}
    return out


@settings(max_examples=20, deadline=None)
@given(st.lists(st.tuples(st.sampled_from([0, 1, 2, 3, "a", "1"]), st.sampled_from([0, 1, 2, 3, "a", "1"])),
                min_size=1, max_size=15),
       st.sampled_from(["p(X, Z) :- p(X, Y), e(Y, Z).", "p(X, Z) :- e(X, Y), p(Y, Z)."]))
def test_recursive_cte_equals_a_breadth_first_search(edges, rule):
    edges = [(0, "a"), ("a", 0)] + edges  # both columns mixed, so the recursive rule can fire (else: the loop)
    text = "".join(f"e({_value(a)}, {_value(b)}). " for a, b in edges) + "p(X, Y) :- e(X, Y). " + rule
    program = crl.parse(text)
    model = crl.evaluate(program, engine="duckdb", proofs=False)
    assert "one recursive CTE" in model.engines[0][2], model.engines
    assert model.facts("p") == _closure(edges) == crl.evaluate(program, proofs=False).facts("p")


def test_auto_keeps_deep_strata_in_python_and_takes_linear_ones_without_proofs(monkeypatch):
    monkeypatch.setattr(duck, "AUTO_INPUT", 50)
    chain = crl.parse("".join(f"e({i}, {i + 1}). " for i in range(100)) +
                      "p(X, Y) :- e(X, Y). p(X, Z) :- p(X, Y), e(Y, Z).")
    deep = crl.evaluate(chain, engine="auto")
    assert deep.engines[0][1] == "python"  # big enough input, but every iteration derives few facts
    flat = crl.evaluate(chain, engine="auto", proofs=False)
    assert flat.engines[0][1] == "duckdb" and "recursive CTE" in flat.engines[0][2]
    assert flat.facts("p") == deep.facts("p") == _closure((i, i + 1) for i in range(100))


# A stratum's facts stay in DuckDB when it ends (`model.store.kept`): the model counts, looks up, streams, matches
# goals and extracts proofs from there, and moves a relation into Python only for what it cannot answer there.
def _answers(program, engine: str, proofs: bool):
    from crl import api

    return api.answer(program, every=True, proofs=proofs, engine=engine)


def _printed(answers, format: str, count: bool) -> str:
    import io

    out = io.StringIO()
    answers.write(out, format, count=count)
    return out.getvalue()


def _values(model, pred) -> list:
    """Values to look up: every value of the relation's facts, a symbol and an integer that spell alike."""
    return sorted({v for row in model.facts(pred) for v in row} | {1, "1", "zz"}, key=repr)


def assert_kept_like_python(program, proofs: bool) -> int:
    """The DuckDB model answers every question of a model as the Python one; returns how many relations it
    kept in DuckDB."""
    import itertools

    try:
        python = _answers(program, "python", proofs)
    except crl.CrlError as exc:
        assert outcome(program, "duckdb", proofs) == exc.code
        return 0
    expected, answers = python, _answers(program, "duckdb", proofs)
    python, model = python.model, answers.model
    kept = len(model.store.kept) if model.store is not None else 0
    for pred, (arity, _) in sorted(program.arities.items()):
        assert model.count(pred) == python.count(pred), pred
        assert list(model.sorted_facts(pred)) == list(python.sorted_facts(pred)), pred
        assert model.facts(pred) == python.facts(pred), pred
        values = _values(python, pred)
        for args in itertools.islice(itertools.product(values, repeat=arity), 30):
            assert model.contains(pred, args) == python.contains(pred, args), (pred, args)
        for value in values[:6] if arity else ():  # a goal: a constant, then one variable repeated
            goal = crl.parse_query(format_fact(pred, (value,))[:-1] + ", X" * (arity - 1) + ")").body[0]
            assert model.matching(goal) == python.matching(goal), (pred, value)
    for format in ("text", "json", "csv"):  # what `crl run` prints; the DuckDB side streams kept relations
        for count in (True, False):
            assert _printed(answers, format, count) == _printed(expected, format, count), (format, count)
    if proofs:
        for pred in sorted(program.derived()):
            for args in sorted(model.facts(pred), key=repr)[:5]:
                fact = format_fact(pred, args)
                proof = model.proof(fact)
                assert crl.check(proof.to_json()).valid, fact
                assert proof.height == python.proof(fact).height, fact
    return kept


def test_kept_relations_answer_as_the_python_engine():
    seen = []

    @settings(max_examples=8, derandomize=True, database=None, deadline=None)
    @given(st.one_of(strategies.programs().map(lambda pair: pair[1]), mixed_programs()), st.booleans())
    def check(text, proofs):
        note(text)
        seen.append(assert_kept_like_python(crl.parse(text, "generated.crl"), proofs))

    check()
    assert sum(seen) > 0, seen  # fails if nothing is ever kept in DuckDB


def test_a_python_stratum_reading_a_kept_relation_gets_it_moved():
    # big/2 holds an integer beyond 64 bits, so its stratum (big, mid) stays in Python and reads path from DuckDB;
    # top's stratum runs on DuckDB again
    program = crl.parse('e(1, 2). e(2, 3). e(3, "1"). path(X, Y) :- e(X, Y). path(X, Z) :- path(X, Y), e(Y, Z). '
                        'big(X, 100000000000000000000) :- path(X, "1"), not path(X, X). mid(X) :- big(X, _). '
                        'top(X) :- path(X, 3), not mid(X).')
    for proofs in (True, False):
        model = assert_same(program, "duckdb", proofs=proofs)
        assert [engine for _, engine, _ in model.engines] == ["duckdb", "python", "duckdb"], model.engines
        assert model.store.kept == {"top"}  # path moved to Python for big's stratum; top stayed in DuckDB
        assert model.facts("top") == set() and model.facts("mid") == {(1,), (2,), (3,)}
        assert_kept_like_python(program, proofs)


def test_a_query_or_relation_moves_a_kept_relation_to_python():
    program = crl.parse('e(1, 2). e(2, a). path(X, Y) :- e(X, Y). path(X, Z) :- path(X, Y), e(Y, Z).')
    model = crl.evaluate(program, engine="duckdb")
    assert model.store.kept == {"path"} and len(model.relation("e")) == 2
    assert model.query("path(1, X)") == [{"X": 2}, {"X": "a"}]
    assert model.store.kept == set()
    assert set(model.relation("path").facts) == {(1, 2), (1, "a"), (2, "a")}
    assert crl.check(model.proof("path(1, a)").to_json()).valid  # provenance still read from DuckDB


def test_cli_counts_and_proves_from_a_kept_relation(tmp_path, capsys):
    from crl.cli import main

    path = tmp_path / "p.crl"
    path.write_text("e(1,2). e(2,3). e(3,1). p(X,Y) :- e(X,Y). p(X,Z) :- p(X,Y), e(Y,Z).\n")
    for flags in ([], ["--no-proofs"]):
        assert main(["run", str(path), "--count", *flags]) == 0
        expected = capsys.readouterr().out
        assert main(["run", str(path), "--count", "--engine", "duckdb", *flags]) == 0
        assert capsys.readouterr().out == expected == "p/2: 9 facts\n"
    out = tmp_path / "proof.json"
    assert main(["prove", "p(1, 1)", str(path), "--engine", "duckdb", "-o", str(out)]) == 0
    assert main(["check", str(out)]) == 0


@pytest.mark.parametrize("block", [1, 1000])
def test_lookups_in_big_tables_by_block_or_by_key(monkeypatch, block):
    # every table counts as big: a lookup fetches the facts sharing its first value (kept when at most `block`)
    monkeypatch.setattr(duck, "SCAN_ROWS", 0)
    monkeypatch.setattr(duck, "BLOCK_ROWS", block)
    program = crl.parse('e(1, 2). e(2, 3). e(3, "1"). e("1", 1). e(a, 1). e(1, a). '
                        'path(X, Y) :- e(X, Y). path(X, Z) :- path(X, Y), e(Y, Z). t(X, Y, X) :- path(X, Y).')
    for proofs in (True, False):
        assert assert_kept_like_python(program, proofs) == 2


def test_auto_moving_late_records_pythons_compact_provenance_and_its_proofs_check():
    # Python evaluates the first iterations of the stratum with one Derived(rule, iteration) per rule run, as the
    # Python engine does; once the stratum has moved and its relation is back in Python, a premise DuckDB derived
    # (DEFERRED) ranks after every fact Python derived, so a proof of a Python-derived fact never uses one
    from crl.engine.relation import Derived

    moved = []

    @settings(max_examples=60, derandomize=True, database=None, deadline=None)
    @given(st.lists(st.tuples(st.integers(0, 9), st.integers(0, 9)), min_size=12, max_size=30),
           st.integers(1, 4), st.sampled_from(["p(X, Y), e(Y, Z)", "e(Y, Z), p(X, Y)"]))
    def check(edges, extra, body):
        threshold = len(set(edges)) + extra  # more than the first iteration derives: a later one moves it
        # (with e first, looking for a fact's premises meets the facts DuckDB derived before Python's)
        program = crl.parse("".join(f"e({a}, {b}). " for a, b in edges) + f"p(X, Y) :- e(X, Y). p(X, Z) :- {body}.")
        python = crl.evaluate(program)
        old = duck.AUTO_DELTA
        duck.AUTO_DELTA = threshold
        try:
            model = crl.evaluate(program, engine="auto")
        finally:
            duck.AUTO_DELTA = old
        held = dict(model._relations["p"].facts)  # what Python derived before the stratum moved, if it did
        assert all(type(prov) is Derived for prov in held.values()), held
        note(model.engines)
        if model.engines[0][1] == "duckdb":
            moved.append(max((prov.rank for prov in held.values()), default=0))
        assert set(model.relation("p").facts) == python.facts("p")  # moves a kept relation back
        for args in sorted(python.facts("p")):
            fact = format_fact("p", args)
            proof = model.proof(fact)
            assert crl.check(proof.to_json()).valid, fact
            assert proof.height == python.proof(fact).height, fact

    check()
    assert moved and max(moved) >= 2, moved  # fails if no stratum moves after Python ran two iterations or more


def test_auto_with_proofs_reads_the_columns_only_when_a_stratum_would_move(monkeypatch):
    """The column kinds cost a pass over every input fact (seconds at millions): `auto` with proofs starts every
    stratum in Python, so it asks what the columns hold only when an iteration is big enough to move; a stratum
    SQL cannot take then stays in Python and says why."""
    from crl.engine import sql

    def chain(extra: str = ""):
        return crl.parse("".join(f"e({i}, {i + 1}).\n" for i in range(30)) + extra +
                         "p(X, Y) :- e(X, Y).\np(X, Z) :- p(X, Y), e(Y, Z).\n")

    calls = []
    real = sql.column_types
    monkeypatch.setattr(sql, "column_types", lambda program: calls.append(1) or real(program))
    assert crl.evaluate(chain(), engine="auto").engines[0][1] == "python" and calls == []
    monkeypatch.setattr(duck, "AUTO_DELTA", 5)
    moved = crl.evaluate(chain(), engine="auto")
    assert moved.engines[0][1] == "duckdb" and calls == [1], moved.engines
    huge = chain(f"e(100, {2 ** 70}).\n")
    stayed = crl.evaluate(huge, engine="auto")
    assert stayed.engines[0][1] == "python" and "beyond 64 bits" in stayed.engines[0][2], stayed.engines
    assert stayed.facts("p") == crl.evaluate(huge).facts("p")
