"""The engine against the naive reference evaluator (tests/reference.py), and the classics by hand.

Property tests: on generated programs (tests/strategies.py), ``crl.evaluate(crl.parse(text))`` has exactly the
reference's model, with and without proofs, whether facts come in the text or through ``add_facts``, and
``model.query`` returns exactly the reference's answers. Hand-written cases pin the shapes semi-naive
evaluation gets wrong first: non-linear and mutual recursion, 0-ary atoms, negation over a finished stratum,
an empty delta, a 3000-step chain, and the arithmetic and spelling corners of the language.
"""

from __future__ import annotations

import pytest
from hypothesis import given, note, reject
from hypothesis import strategies as st

import crl
import reference as ref
import strategies

BUDGET = 300_000  # reference match steps; the rare program beyond it is skipped, not slow


def reference_model(program: ref.Program) -> dict[str, set]:
    try:
        return ref.evaluate(program, max_steps=BUDGET)
    except ref.TooLarge:
        reject()


def assert_same_model(got: dict[str, set], expected: dict[str, set], what: str) -> None:
    """Equal for every predicate either side knows; a predicate missing on one side is empty there."""
    for pred in sorted(set(got) | set(expected)):
        engine, oracle = set(got.get(pred, ())), expected.get(pred, set())
        assert engine == oracle, (
            f"{what}: {pred}: engine has {sorted(engine - oracle, key=repr)} extra, "
            f"misses {sorted(oracle - engine, key=repr)}")


@given(strategies.programs())
def test_model_equals_the_reference(pair):
    program, text = pair
    note(text)
    expected = reference_model(program)
    parsed = crl.parse(text, "generated.crl")
    for proofs in (True, False):
        assert_same_model(crl.evaluate(parsed, proofs=proofs).relations(), expected, f"proofs={proofs}")


@given(strategies.programs_with_added_facts())
def test_facts_added_through_the_api_are_facts_like_any_other(triple):
    program, text, calls = triple
    note(text)
    note(f"add_facts calls: {calls}")
    expected = reference_model(program)
    parsed = crl.parse(text, "generated.crl")
    for pred, rows in calls:
        parsed.add_facts(pred, rows)
    assert_same_model(crl.evaluate(parsed, proofs=False).relations(), expected, "with add_facts")
    assert_same_model(crl.evaluate(parsed).relations(), expected, "with add_facts, proofs")


@given(strategies.programs(), st.data())
def test_query_answers_equal_the_reference(pair, data):
    program, text = pair
    note(text)
    expected = reference_model(program)
    model = crl.evaluate(crl.parse(text, "generated.crl"))
    for _ in range(3):
        query, atom = data.draw(strategies.queries(program, expected), label="query")
        got = model.query(query)
        assert all(isinstance(a, dict) for a in got), got
        assert canonical(got) == canonical(ref.answers(expected, atom)), query


def canonical(answers: list[dict]) -> list[tuple]:
    """Answers as sorted binding lists, keeping duplicates, so that neither list nor key order matters."""
    return sorted((tuple(sorted(a.items())) for a in answers), key=repr)


# Hand-written cases ------------------------------------------------------------------------------------------

def run(text: str, **added) -> dict[str, set]:
    """The engine's relations, which must not depend on recording proofs."""
    models = []
    for proofs in (True, False):
        program = crl.parse(text, "case.crl")
        for pred, rows in added.items():
            program.add_facts(pred, rows)
        models.append(crl.evaluate(program, proofs=proofs).relations())
    with_proofs, without = models
    for pred in set(with_proofs) | set(without):
        assert with_proofs.get(pred, set()) == without.get(pred, set()), pred
    return with_proofs


def closure(edges) -> set[tuple]:
    """Transitive closure by repeated squaring, in plain Python."""
    path = set(edges)
    while True:
        more = path | {(x, w) for x, y in path for z, w in path if y == z}
        if more == path:
            return path
        path = more


CHAIN5 = "edge(a, b). edge(b, c). edge(c, d). edge(d, e). edge(e, f).\n"


def test_non_linear_recursion():
    got = run(CHAIN5 + "path(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), path(Y, Z).\n")
    edges = {("a", "b"), ("b", "c"), ("c", "d"), ("d", "e"), ("e", "f")}
    assert got["path"] == closure(edges) and len(got["path"]) == 15


def test_non_linear_recursion_on_a_cycle_with_a_self_join():
    text = ("edge(1, 2). edge(2, 3). edge(3, 1). edge(3, 4).\n"
            "path(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), path(Y, Z).\n"
            "cyclic(X) :- path(X, X).\n")
    got = run(text)
    assert got["path"] == closure({(1, 2), (2, 3), (3, 1), (3, 4)})
    assert got["cyclic"] == {(1,), (2,), (3,)}


def test_mutual_recursion():
    text = ("succ(0, 1). succ(1, 2). succ(2, 3). succ(3, 4). succ(4, 5). succ(5, 6).\n"
            "even(0).\n"
            "odd(Y) :- even(X), succ(X, Y).\n"
            "even(Y) :- odd(X), succ(X, Y).\n")
    got = run(text)
    assert got["even"] == {(0,), (2,), (4,), (6,)}
    assert got["odd"] == {(1,), (3,), (5,)}


def test_zero_ary_atoms():
    text = ("ready.\nedge(a, b).\n"
            "go :- ready, edge(a, b).\n"
            "stuck :- ready, not go.\n"
            "never :- edge(b, a).\n"
            "also :- go, not never.\n"
            "p(X) :- go, edge(X, _).\n")
    got = run(text)
    assert got["go"] == {()} and got["also"] == {()}
    assert got.get("stuck", set()) == set() and got.get("never", set()) == set()
    assert got["p"] == {("a",)}


def test_empty_parens_are_the_zero_ary_atom():
    got = run("p(). q :- p. r() :- p(). s :- q(), r.\n")
    assert all(got[x] == {()} for x in "pqrs")


def test_negation_over_a_finished_stratum():
    text = ("node(a). node(b). node(c). node(d). node(e).\n"
            "edge(a, b). edge(b, c). edge(c, a). edge(d, e).\n"
            "unreached(X) :- node(X), not reach(X).\n"   # before the rules it negates: strata decide
            "reach(a).\n"
            "reach(Y) :- reach(X), edge(X, Y).\n"
            "lonely(X) :- node(X), not edge(X, _), not edge(_, X).\n"
            "sink(X) :- node(X), not edge(X, _).\n")
    got = run(text)
    assert got["reach"] == {("a",), ("b",), ("c",)}
    assert got["unreached"] == {("d",), ("e",)}
    assert got.get("lonely", set()) == set()
    assert got["sink"] == {("e",)}


def test_negation_of_a_derived_predicate_two_strata_down():
    text = ("n(1). n(2). n(3). n(4).\n"
            "big(X) :- n(X), X > 2.\n"
            "small(X) :- n(X), not big(X).\n"
            "odd_small(X) :- small(X), X mod 2 = 1.\n"
            "rest(X) :- n(X), not odd_small(X), not big(X).\n")
    got = run(text)
    assert got["small"] == {(1,), (2,)}
    assert got["odd_small"] == {(1,)}
    assert got["rest"] == {(2,)}


def test_an_empty_delta_a_rule_that_never_fires():
    text = ("edge(1, 2). edge(2, 3).\n"
            "loop(X) :- edge(X, X).\n"
            "far(X) :- edge(X, Y), Y > 100.\n"
            "spin(Y) :- spin(X), edge(X, Y).\n"          # recursive with no base: empty from the start
            "after(X) :- loop(X).\n"
            "ok(X) :- edge(X, _), not loop(X).\n")
    got = run(text)
    for pred in ("loop", "far", "spin", "after"):
        assert got.get(pred, set()) == set(), pred
    assert got["ok"] == {(1,), (2,)}


def test_reachability_along_a_3000_step_chain():
    n = 3000
    text = "reach(0).\nreach(Y) :- reach(X), edge(X, Y).\n"
    got = run(text, edge=[(i, i + 1) for i in range(n)])
    assert got["reach"] == {(i,) for i in range(n + 1)}


def test_reachability_along_a_3000_step_chain_written_in_the_text():
    n = 3000
    facts = "".join(f"edge(n{i}, n{i + 1}).\n" for i in range(n))
    got = run(facts + "reach(n0).\nreach(Y) :- reach(X), edge(X, Y).\n")
    assert len(got["reach"]) == n + 1 and ("n3000",) in got["reach"]


def test_proof_of_the_end_of_a_3000_step_chain():
    n = 3000
    program = crl.parse("reach(0).\nreach(Y) :- reach(X), edge(X, Y).\n")
    program.add_facts("edge", [(i, i + 1) for i in range(n)])
    proof = crl.evaluate(program).proof(f"reach({n})").to_json()
    assert proof["goal"] == {"pred": "reach", "args": [n]}
    assert sum(1 for node in proof["nodes"] if "rule" in node) == n


def test_transitive_closure_of_a_1000_chain():
    n = 1000
    text = "path(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), edge(Y, Z).\n"
    got = run(text, edge=[(i, i + 1) for i in range(n)])
    assert got["path"] == {(i, j) for i in range(n + 1) for j in range(i + 1, n + 1)}


def test_same_generation():
    parent = [("ann", "bob"), ("ann", "cat"), ("bob", "dan"), ("bob", "eve"), ("cat", "fay"), ("fay", "gus"),
              ("eve", "hal")]
    text = ("".join(f"parent({p}, {c}).\n" for p, c in parent) +
            "person(X) :- parent(X, _).\nperson(X) :- parent(_, X).\n"
            "sg(X, X) :- person(X).\n"
            "sg(X, Y) :- parent(XP, X), sg(XP, YP), parent(YP, Y).\n")
    got = run(text)
    people = {p for pair in parent for p in pair}
    sg = {(x, x) for x in people}
    while True:
        more = sg | {(x, y) for xp, x in parent for yp, y in parent if (xp, yp) in sg}
        if more == sg:
            break
        sg = more
    assert got["sg"] == sg
    assert ("dan", "fay") in sg and ("gus", "hal") in sg


def test_truncating_division_and_mod_on_negative_numbers():
    text = ("pair(-7, 2). pair(7, -2). pair(-7, -2). pair(7, 2). pair(0, -3). pair(-1, 5).\n"
            "r(X, Y, X / Y, X mod Y) :- pair(X, Y).\n")
    got = run(text)
    assert got["r"] == {(-7, 2, -3, -1), (7, -2, -3, 1), (-7, -2, 3, -1), (7, 2, 3, 1), (0, -3, 0, 0),
                        (-1, 5, 0, -1)}


def test_arithmetic_in_bodies_and_heads():
    text = ("n(0). n(3). n(-4).\n"
            "next(X, Y) :- n(X), Y = X + 1, Y <= 3.\n"
            "up(0).\nup(X + 1) :- up(X), X < 4.\n"
            "neg(X, -X, -(X - 1)) :- n(X).\n"
            "mix(X, Y) :- n(X), Y = (X * 2 - 1) / 3.\n"
            "cmp(X) :- n(X), X * X > 2 * X + 1.\n")
    got = run(text)
    assert got["next"] == {(0, 1), (-4, -3)}
    assert got["up"] == {(i,) for i in range(5)}
    assert got["neg"] == {(0, 0, 1), (3, -3, -2), (-4, 4, 5)}
    assert got["mix"] == {(0, 0), (3, 1), (-4, -3)}
    assert got["cmp"] == {(3,), (-4,)}


def test_bitwise_operators():
    text = ("pair(12, 10). pair(-5, 3). pair(-8, 1).\n"
            "b(X, Y, X band Y, X bor Y, X bxor Y) :- pair(X, Y).\n"
            "s(X, X bshl 2, X bshr 1, 1 bshl 63) :- pair(X, _).\n")
    got = run(text)
    assert got["b"] == {(x, y, x & y, x | y, x ^ y) for x, y in [(12, 10), (-5, 3), (-8, 1)]}
    assert got["s"] == {(x, x << 2, x >> 1, 2 ** 63) for x in (12, -5, -8)}


def test_integers_are_arbitrary_precision():
    got = run("n(1000000007).\nbig(X * X * X) :- n(X).\nhuge((1 bshl 63) * 4) :- n(_).\n")
    assert got["big"] == {(1000000007 ** 3,)}
    assert got["huge"] == {(2 ** 65,)}


def test_bare_and_quoted_symbols_are_the_same_constant():
    text = ('e(a). f("a"). g("New York"). h(3). h("3").\n'
            'same :- e(X), f(X).\n'
            'quoted(X) :- e(X), X = "a".\n'
            'bare(X) :- f(X), X = a.\n'
            'city(X) :- g(X), X != a.\n'
            'text(X) :- h(X), X = "3".\n'
            'num(X) :- h(X), X = 3.\n')
    got = run(text)
    assert got["e"] == got["f"] == {("a",)}
    assert got["same"] == {()}
    assert got["quoted"] == got["bare"] == {("a",)}
    assert got["city"] == {("New York",)}
    assert got["text"] == {("3",)} and got["num"] == {(3,)}


def test_anonymous_variables_are_distinct():
    got = run("f(a, 1). g(a, 2).\nboth(X) :- f(X, _), g(X, _).\nself(X) :- f(X, _), f(_, X).\n")
    assert got["both"] == {("a",)}
    assert got.get("self", set()) == set()


def test_user_variables_that_look_like_renamed_anonymous_ones():
    # the compiler renames `_` to `_1`, `_2`, ...; a user's own `_1` must stay a different variable
    got = run("f(a, b). f(b, c). g(b, z).\n"
              "p(X, _1) :- f(X, _1), not g(X, _).\n"
              "q(_1) :- f(_, _1), f(_1, _).\n")
    assert got["p"] == {("a", "b")}
    assert got["q"] == {("b",)}


def test_repeated_variables_and_constants_in_atoms():
    got = run("t(a, a, b). t(a, b, b). t(b, b, b). t(c, a, c).\n"
              "xx(X) :- t(X, X, _).\nxyx(X, Y) :- t(X, Y, X).\nab(Z) :- t(a, Z, b).\n")
    assert got["xx"] == {("a",), ("b",)}
    assert got["xyx"] == {("b", "b"), ("c", "a")}
    assert got["ab"] == {("a",), ("b",)}


def test_facts_of_a_derived_predicate_and_added_facts_join_the_same_relation():
    got = run("path(x, y).\npath(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), edge(Y, Z).\nedge(a, b).\n",
              edge=[("b", "c"), ("y", "z")], path=[("c", "d")])
    assert got["path"] == {("x", "y"), ("x", "z"), ("a", "b"), ("b", "c"), ("a", "c"), ("y", "z"), ("c", "d")}


@pytest.mark.parametrize("text, code", [
    ("n(a).\np(X + 1) :- n(X).\n", "type_error"),
    ("n(a).\np(X) :- n(X), X < 3.\n", "type_error"),
    ("n(0).\np(Y) :- n(X), Y = 1 / X.\n", "division_by_zero"),
    ("n(0).\np(Y) :- n(X), Y = 1 mod X.\n", "division_by_zero"),
    ("n(64).\np(Y) :- n(X), Y = 1 bshl X.\n", "arithmetic_error"),
    ("n(-1).\np(Y) :- n(X), Y = 1 bshr X.\n", "arithmetic_error"),
])
def test_arithmetic_errors_are_reported_with_their_code(text, code):
    with pytest.raises(crl.CrlError) as caught:
        crl.evaluate(crl.parse(text, "case.crl"))
    assert caught.value.code == code


def test_cyclic_negation_is_rejected():
    with pytest.raises(crl.CrlError) as caught:
        crl.evaluate(crl.parse("n(a).\nwin(X) :- n(X), not lose(X).\nlose(X) :- n(X), not win(X).\n"))
    assert caught.value.code == "cyclic_negation"


def test_query_answers_on_a_known_model():
    model = crl.evaluate(crl.parse(CHAIN5 + "path(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), edge(Y, Z).\n"
                                   "ready.\n"))
    assert canonical(model.query("path(d, X)")) == [(("X", "e"),), (("X", "f"),)]
    assert model.query("path(a, f)") == [{}]
    assert model.query("path(f, a)") == []
    assert model.query("ready") == [{}]
    assert len(model.query("path(X, Y)")) == 15


@given(st.sets(st.tuples(st.integers(0, 7), st.integers(0, 7)), max_size=20), st.booleans())
def test_a_relation_of_the_layer_finished_in_its_first_pass_meets_the_growing_one_once(edges, step_first):
    # The planner's shape: `step` is derived in the first pass of the layer and never grows,
    # `at` grows from one fact. The variant on `step`'s delta meets `at` when all of `at` is new
    # (iteration 2), so evaluation skips whichever variant comes second (crl/engine/evaluate.py,
    # `_delta_runs`): no fact and no shortest proof may be lost.
    from crl.proof import extract

    body = "step(X, Y), at(X)" if step_first else "at(X), step(X, Y)"
    text = ("start(0).\n" + "".join(f"edge({x}, {y}).\n" for x, y in sorted(edges)) +
            f"step(X, Y) :- edge(X, Y).\nat(X) :- start(X).\nat(Y) :- {body}.\n")
    distance = {0: 0}
    frontier = [0]
    while frontier:  # a plain BFS over the edges
        reached = {y for x, y in edges if x in frontier and y not in distance}
        distance |= {y: distance[frontier[0]] + 1 for y in reached}
        frontier = sorted(reached)
    model = crl.evaluate(crl.parse(text, "case.crl"))
    assert model.facts("at") == {(x,) for x in distance}
    for (x,) in model.facts("at"):
        proof = extract(model, "at", (x,))
        assert proof.height == distance[x] + 1 and crl.check(proof.to_json()).valid
    assert run(text)["at"] == {(x,) for x in distance}


@given(st.dictionaries(st.integers(0, 9), st.sets(st.integers(0, 9), min_size=1, max_size=3), max_size=10),
       st.dictionaries(st.integers(0, 9), st.sets(st.integers(0, 9), min_size=1, max_size=3), max_size=10),
       st.booleans())
def test_joins_read_an_index_of_bare_singles_and_one_of_buckets_alike(left, right, negate):
    # An index keeps a key's one tuple bare when at least half its keys hold one (crl/engine/relation.py),
    # and each compiled rule is written in two versions, for that form and for buckets only
    # (crl/engine/compile.py). Drawn relations land on either side of the line, at each of a
    # three-lookup join's atoms, with proofs (premises read off the index) on and off.
    facts = "".join(f"{name}({k}, {v}).\n" for name, table in (("l", left), ("r", right))
                    for k, values in sorted(table.items()) for v in sorted(values))
    guard = ", not r(Z, X)" if negate else ""
    text = facts + f"s(X, Z) :- l(X, Y), r(Y, Z).\nt(X, W) :- s(X, Z), l(Z, Y), r(Y, W){guard}.\n" \
        "u(X) :- t(X, W), l(W, Y), r(Y, X).\nt(X, W) :- t(X, Z), s(Z, W).\n"
    note(text)
    ls, rs = ({(k, v) for k, values in table.items() for v in values} for table in (left, right))
    s = {(x, z) for x, y in ls for y2, z in rs if y == y2}
    t = {(x, w) for x, z in s for z2, y in ls if z == z2 for y2, w in rs if y == y2 and not (negate and (z, x) in rs)}
    while True:
        more = t | {(x, w) for x, z in t for z2, w in s if z == z2}
        if more == t:
            break
        t = more
    u = {(x,) for x, w in t for w2, y in ls if w == w2 for y2, x2 in rs if y == y2 and x2 == x}
    from crl.proof import extract

    for proofs in (False, True):
        model = crl.evaluate(crl.parse(text, "case.crl"), proofs=proofs)
        assert (model.facts("s"), model.facts("t"), model.facts("u")) == (s, t, u)
    for pred, rows in (("t", t), ("u", u)):
        for row in sorted(rows)[:5]:
            assert crl.check(extract(model, pred, row).to_json()).valid
