"""The reference evaluator (tests/reference.py) on cases computed by hand, and the strategies'
promises (tests/strategies.py) on generated programs. The oracle can be wrong too; these pin it."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

import reference as ref
import strategies
from reference import ANON, Atom, Cmp, Expr, Not, Program, Rule, Var

X, Y, Z = Var("X"), Var("Y"), Var("Z")


def facts(pred, *rows):
    return tuple((pred, row) for row in rows)


def rule(head, *body):
    return Rule(head, tuple(body))


CHAIN = facts("edge", ("a", "b"), ("b", "c"), ("c", "d"))
NODES = facts("node", ("a",), ("b",), ("c",), ("d",), ("e",))


def test_transitive_closure_left_linear_and_non_linear():
    base = rule(Atom("path", (X, Y)), Atom("edge", (X, Y)))
    left = rule(Atom("path", (X, Z)), Atom("path", (X, Y)), Atom("edge", (Y, Z)))
    both = rule(Atom("path", (X, Z)), Atom("path", (X, Y)), Atom("path", (Y, Z)))
    expected = {("a", "b"), ("b", "c"), ("c", "d"), ("a", "c"), ("b", "d"), ("a", "d")}
    assert ref.evaluate(Program(CHAIN, (base, left)))["path"] == expected
    assert ref.evaluate(Program(CHAIN, (base, both)))["path"] == expected


def test_stages_are_t_p_iterations():
    base = rule(Atom("path", (X, Y)), Atom("edge", (X, Y)))
    left = rule(Atom("path", (X, Z)), Atom("path", (X, Y)), Atom("edge", (Y, Z)))
    both = rule(Atom("path", (X, Z)), Atom("path", (X, Y)), Atom("path", (Y, Z)))
    linear = ref.stages(Program(CHAIN, (base, left)))
    assert linear[("edge", ("a", "b"))] == 0
    assert linear[("path", ("a", "b"))] == 1
    assert linear[("path", ("a", "c"))] == 2
    assert linear[("path", ("a", "d"))] == 3
    # doubling: path(a, d) from path(a, b) and path(b, d), both of stage <= 2
    assert ref.stages(Program(CHAIN, (base, both)))[("path", ("a", "d"))] == 3
    four = facts("edge", ("a", "b"), ("b", "c"), ("c", "d"), ("d", "e"))
    assert ref.stages(Program(four, (base, left)))[("path", ("a", "e"))] == 4
    assert ref.stages(Program(four, (base, both)))[("path", ("a", "e"))] == 3


def test_stage_of_a_fact_that_is_also_input_is_zero():
    program = Program(facts("e", ("a",)) + facts("p", ("a",)), (rule(Atom("p", (X,)), Atom("e", (X,))),))
    assert ref.stages(program) == {("e", ("a",)): 0, ("p", ("a",)): 0}


def test_stages_refuse_negation():
    program = Program(NODES, (rule(Atom("p", (X,)), Atom("node", (X,)), Not(Atom("q", (X,)))),
                              rule(Atom("q", (X,)), Atom("node", (X,)), Cmp("=", X, "a"))))
    with pytest.raises(ref.RefError):
        ref.stages(program)


def test_negation_over_a_finished_stratum():
    reach = (rule(Atom("reach", ("a",)), Atom("node", ("a",))),
             rule(Atom("reach", (Y,)), Atom("reach", (X,)), Atom("edge", (X, Y))),
             rule(Atom("cut", (X,)), Atom("node", (X,)), Not(Atom("reach", (X,)))))
    # the negating rule comes first: stratification, not rule order, must decide
    model = ref.evaluate(Program(NODES + CHAIN, reach[2:] + reach[:2]))
    assert model["reach"] == {("a",), ("b",), ("c",), ("d",)}
    assert model["cut"] == {("e",)}
    assert ref.stratify(Program(NODES + CHAIN, reach)) == {"node": 0, "edge": 0, "reach": 0, "cut": 1}


def test_strata_of_a_three_level_program():
    program = Program(NODES, (
        rule(Atom("p", (X,)), Atom("node", (X,)), Cmp("!=", X, "a")),
        rule(Atom("q", (X,)), Atom("node", (X,)), Not(Atom("p", (X,)))),
        rule(Atom("r", (X,)), Atom("q", (X,)), Not(Atom("p", (X,)))),
        rule(Atom("s", (X,)), Atom("node", (X,)), Not(Atom("r", (X,)))),
    ))
    assert ref.stratify(program) == {"node": 0, "p": 0, "q": 1, "r": 1, "s": 2}
    model = ref.evaluate(program)
    assert model["q"] == model["r"] == {("a",)}
    assert model["s"] == {("b",), ("c",), ("d",), ("e",)}


def test_cyclic_negation_is_refused():
    program = Program(NODES, (rule(Atom("win", (X,)), Atom("node", (X,)), Not(Atom("lose", (X,)))),
                              rule(Atom("lose", (X,)), Atom("node", (X,)), Not(Atom("win", (X,))))))
    with pytest.raises(ref.CyclicNegation):
        ref.evaluate(program)


def test_anonymous_is_existential_under_not_and_fresh_in_positive_atoms():
    program = Program(NODES + CHAIN + facts("f", ("a", 1)) + facts("g", ("a", 2)), (
        rule(Atom("sink", (X,)), Atom("node", (X,)), Not(Atom("edge", (X, ANON)))),
        rule(Atom("both", (X,)), Atom("f", (X, ANON)), Atom("g", (X, ANON))),
    ))
    model = ref.evaluate(program)
    assert model["sink"] == {("d",), ("e",)}
    assert model["both"] == {("a",)}


def test_named_variables_only_under_not_are_existential_and_a_repeated_one_forces_equal_positions():
    P = Var("P")
    program = Program(facts("n", (1,), (2,), (3,)) + facts("s", (1, 5, 5), (2, 5, 6), (3, 7, 8)), (
        rule(Atom("same", (X,)), Atom("n", (X,)), Not(Atom("s", (X, P, P)))),
        rule(Atom("none", (X,)), Atom("n", (X,)), Not(Atom("s", (X, 5, P)))),
    ))
    model = ref.evaluate(program)
    assert model["same"] == {(2,), (3,)}
    assert model["none"] == {(3,)}


def test_zero_ary_atoms():
    program = Program(facts("ready", ()) + NODES, (
        rule(Atom("go"), Atom("ready"), Atom("node", ("a",))),
        rule(Atom("stuck"), Atom("ready"), Not(Atom("go"))),
        rule(Atom("never"), Atom("node", ("z",))),
    ))
    model = ref.evaluate(program)
    assert model["go"] == {()} and model["stuck"] == set() and model["never"] == set()


def test_assignment_chain_and_guards():
    nums = facts("num", (0,), (1,), (2,))
    program = Program(nums, (
        rule(Atom("next", (X, Y)), Atom("num", (X,)), Cmp("=", Y, Expr("+", (X, 1))), Cmp("<=", Y, 2)),
        # the chain is written backwards: Z needs Y, which needs X
        rule(Atom("sq", (X, Z)), Cmp("=", Z, Expr("*", (Y, Y))), Cmp("=", Y, Expr("+", (X, 1))),
             Atom("num", (X,))),
        rule(Atom("up", (Expr("+", (X, 1)),)), Atom("up", (X,)), Cmp("<", X, 4)),
        rule(Atom("up", (X,)), Atom("num", (X,)), Cmp("=", X, 0)),
    ))
    model = ref.evaluate(program)
    assert model["next"] == {(0, 1), (1, 2)}
    assert model["sq"] == {(0, 1), (1, 4), (2, 9)}
    assert model["up"] == {(0,), (1,), (2,), (3,), (4,)}


def test_equality_compares_constants_of_any_type():
    program = Program(facts("v", ("a",), (3,), ("3",)), (
        rule(Atom("is3", (X,)), Atom("v", (X,)), Cmp("=", X, 3)),
        rule(Atom("not3", (X,)), Atom("v", (X,)), Cmp("!=", X, 3)),
    ))
    model = ref.evaluate(program)
    assert model["is3"] == {(3,)}
    assert model["not3"] == {("a",), ("3",)}


@pytest.mark.parametrize("a, b, quotient, remainder", [
    (7, 2, 3, 1), (-7, 2, -3, -1), (7, -2, -3, 1), (-7, -2, 3, -1), (6, 3, 2, 0), (-1, 5, 0, -1),
])
def test_truncating_division_and_mod(a, b, quotient, remainder):
    assert (ref.trunc_div(a, b), ref.trunc_mod(a, b)) == (quotient, remainder)
    term = Expr("/", (a, b)), Expr("mod", (a, b))
    assert (ref.value(term[0], {}), ref.value(term[1], {})) == (quotient, remainder)


def test_bitwise_and_unary_minus():
    v = lambda op, a, b: ref.value(Expr(op, (a, b)), {})  # noqa: E731
    assert (v("band", 12, 10), v("bor", 12, 10), v("bxor", 12, 10)) == (8, 14, 6)
    assert (v("bshl", 1, 63), v("bshr", -8, 1), v("band", -5, 3)) == (2 ** 63, -4, 3)
    assert ref.value(Expr("neg", (Expr("-", (2, 5)),)), {}) == 3


@pytest.mark.parametrize("term", [
    Expr("/", (1, 0)), Expr("mod", (1, 0)), Expr("+", ("a", 1)), Expr("neg", ("a",)),
    Expr("bshl", (1, 64)), Expr("bshr", (1, -1)),
])
def test_arithmetic_faults(term):
    with pytest.raises(ref.ArithmeticFault):
        ref.value(term, {})


def test_ordering_a_symbol_is_a_fault_and_a_rule_raises_it():
    with pytest.raises(ref.ArithmeticFault):
        ref.compare("<", "a", 1)
    program = Program(facts("v", ("a",)), (rule(Atom("small", (X,)), Atom("v", (X,)), Cmp("<", X, 3)),))
    with pytest.raises(ref.ArithmeticFault):
        ref.evaluate(program)


@pytest.mark.parametrize("bad", [
    rule(Atom("p", (Y,)), Atom("e", (X,))),
    rule(Atom("p", (X,)), Atom("e", (X,)), Not(Atom("e", (Y,))), Not(Atom("q", (Y,)))),
    rule(Atom("p", (X,)), Atom("e", (X,)), Not(Atom("e", (Y,))), Cmp("<", Y, 3)),
    rule(Atom("p", (X,)), Atom("e", (X,)), Cmp("<", Y, 3)),
    rule(Atom("p", (ANON,)), Atom("e", (X,))),
    rule(Atom("p", (X,)), Atom("e", (X,)), Cmp("=", Y, Expr("+", (Z, 1))), Cmp("=", Z, Expr("+", (Y, 1)))),
])
def test_unsafe_rules_are_refused(bad):
    with pytest.raises(ref.UnsafeRule):
        ref.evaluate(Program(facts("e", ("a",)), (bad,)))


def test_arity_mismatch_is_refused():
    with pytest.raises(ref.ArityMismatch):
        ref.evaluate(Program(facts("e", ("a",), ("a", "b"))))


def test_budget_stops_a_large_evaluation():
    many = facts("n", *((i,) for i in range(30)))
    program = Program(many, (rule(Atom("t", (X, Y, Z)), Atom("n", (X,)), Atom("n", (Y,)), Atom("n", (Z,))),))
    with pytest.raises(ref.TooLarge):
        ref.evaluate(program, max_steps=1000)
    assert len(ref.evaluate(program)["t"]) == 30 ** 3


def test_answers_bind_named_variables_only():
    model = {"e": {("a", "b"), ("a", "c"), ("b", "b")}}
    assert ref.answers(model, Atom("e", ("a", X))) == [{"X": "b"}, {"X": "c"}]
    assert ref.answers(model, Atom("e", (X, X))) == [{"X": "b"}]
    assert ref.answers(model, Atom("e", (X, ANON))) == [{"X": "a"}, {"X": "b"}]
    assert ref.answers(model, Atom("e", ("b", "b"))) == [{}]
    assert ref.answers(model, Atom("e", ("c", "b"))) == []


def test_canonical_rendering():
    program = Program(facts("e", ("a", "New York"), ("mod", -2)) + facts("ready", ()), (
        rule(Atom("p", (X, Expr("+", (Y, 1)))), Atom("e", (X, Y)), Cmp(">", Y, -3), Not(Atom("q", (X, ANON)))),
        rule(Atom("r"), Atom("ready"), Cmp("=", Z, Expr("neg", (Expr("mod", (-7, 2)),))), Cmp("!=", Z, "A")),
    ))
    assert strategies.to_text(program) == (
        'e(a, "New York").\n'
        'e("mod", -2).\n'
        'ready.\n'
        'p(X, Y + 1) :- e(X, Y), Y > -3, not q(X, _).\n'
        'r :- ready, Z = -((-7) mod 2), Z != "A".\n'
    )


@settings(max_examples=100)
@given(strategies.programs())
def test_generated_programs_are_safe_stratified_and_error_free(pair):
    program, text = pair
    model = ref.evaluate(program)  # raises on an unsafe, cyclic, ill-typed or faulting program
    defined = {pred for pred, _ in program.facts} | {r.head.pred for r in program.rules}
    assert set(model) == defined, "a predicate is used but never defined"
    assert all(f"{r.head.pred}" in text for r in program.rules)


@settings(max_examples=50)
@given(strategies.positive_programs())
def test_generated_positive_programs_have_no_negation(pair):
    program, _ = pair
    assert not any(isinstance(lit, Not) for r in program.rules for lit in r.body)
    stages = ref.stages(program)
    assert set(stages) == {(p, t) for p, ts in ref.evaluate(program).items() for t in ts}


@settings(max_examples=50)
@given(strategies.programs_with_added_facts())
def test_added_facts_and_text_facts_together_are_the_program(triple):
    program, text, calls = triple
    added = {(pred, row) for pred, rows in calls for row in rows}
    assert added <= set(program.facts)
    in_text = {pred for pred, _ in program.facts if pred not in {p for p, _ in calls}}
    assert all(pred in text for pred in in_text)
