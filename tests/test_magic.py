"""Goal-directed proofs (crl/program/magic.py): the same answers, ranks and checked proofs as full evaluation.

Property tests on generated programs (tests/strategies.py) and goals with constants: the goal's answers equal
the naive reference's (tests/reference.py); the transformed program derives only facts of the full model and
every answer of the goal; the original program evaluated on those facts alone derives each of them at its
full-model rank (for positive programs: the T_P stage the reference computes), so its proofs have the least
height; every proof `crl prove` emits goal-directed is accepted by the checker. Hand-written cases pin negation
of a derived predicate (evaluated in full), comparisons before their inputs are bound, head arithmetic, input
facts of a derived predicate, chains of goals, name clashes, the fallbacks and the command line.
"""

from __future__ import annotations

import pytest
from hypothesis import assume, given, note, reject, settings
from hypothesis import strategies as st

import crl
import reference as ref
import strategies
from crl import api, cli
from crl.engine import evaluate
from crl.errors import EvaluationError, UsageError
from crl.program.magic import transform
from crl.program.query import goal_atom
from crl.proof import extract

BUDGET = 200_000


def _model(program: ref.Program) -> dict[str, set]:
    try:
        return ref.evaluate(program, max_steps=BUDGET)
    except ref.TooLarge:
        reject()


def _drawn(pair, data):
    """A generated program (the reference's and its text), its reference model, and a goal drawn on it."""
    program, text = pair
    note(text)
    model = _model(program)
    goal, ref_atom = _goal(data, program, model)
    note(goal)
    return program, text, model, goal, ref_atom


def _goal(data, program: ref.Program, model: dict[str, set]):
    """A goal on a derived predicate with at least one constant, as text and Atom."""
    derived = {rule.head.pred for rule in program.rules}
    assume(derived)
    for _ in range(8):
        text, atom = data.draw(strategies.queries(program, model), label="goal")
        if atom.pred in derived and any(not isinstance(a, (ref.Var, ref.Anon)) for a in atom.args):
            return text, atom
    reject()


def _relevant_model(parsed, atom):
    """The transformed program's relevant facts, and the original program evaluated on them alone."""
    magic = transform(parsed, [atom])
    assert magic.program is not None, magic.reason
    keep = magic.relevant(evaluate(magic.program, proofs=False))
    return magic, keep, evaluate(parsed, goals=[atom.pred], keep=keep)


def _check_goal_directed(text: str, goal: str, stages: dict | None = None):
    """The checks on the relevant facts; False when there are none to make: no transformation (the goal's rules
    ask for every fact of its predicate) or an arithmetic fault in the transformed program (a goal's constant of
    the wrong type reaching a comparison), on both of which `crl prove` evaluates in full."""
    parsed = crl.parse(text, "generated.crl")
    full = crl.evaluate(parsed)
    atom = goal_atom(goal)
    if transform(parsed, [atom]).program is None:  # the goal's rules ask for all of its predicate
        assert api.prove(parsed, goal).evaluation.startswith("full evaluation") if full.matching(atom) else True
        return parsed, full, False
    try:
        magic, keep, kept = _relevant_model(parsed, atom)
    except EvaluationError as exc:
        assert api.prove(parsed, goal, full=False).evaluation.endswith(exc.code) if full.matching(atom) else True
        return parsed, full, False
    for pred, rows in keep.items():
        assert rows <= full.facts(pred), (pred, sorted(rows - full.facts(pred), key=repr))
        inputs = set(parsed.facts.get(pred, ()))
        assert kept.facts(pred) - inputs == rows - inputs, pred
        for args in rows - inputs:
            height = extract(kept, pred, args).height
            assert height == extract(full, pred, args).height, (pred, args)
            if stages is not None:
                assert height == stages[(pred, args)], (pred, args)
    assert kept.matching(atom) == full.matching(atom)
    return parsed, full, True


@settings(max_examples=35)
@given(strategies.programs(), st.data())
def test_goal_directed_answers_ranks_and_proofs_equal_full_evaluation(pair, data):
    program, text, model, goal, ref_atom = _drawn(pair, data)
    parsed, full, directed = _check_goal_directed(text, goal)
    expected = {tuple(sorted(a.items())) for a in ref.answers(model, ref_atom)}
    atom = goal_atom(goal)
    if not expected and not full.matching(atom):
        with pytest.raises(UsageError, match="not derivable"):
            api.prove(parsed, goal)
        return
    proved = api.prove(parsed, goal, every=True)
    assert proved.evaluation.startswith("goal-directed" if directed else "full evaluation"), proved.evaluation
    got = {p.goal.args for p in proved.proofs}
    assert got == set(full.matching(atom))
    assert {tuple(sorted(a.items())) for a in full.query(goal)} == expected
    for proof in proved.proofs:
        assert proof.height == extract(full, atom.pred, proof.goal.args).height
        result = crl.check(proof.to_json())
        assert result.valid, result.message
    one = api.prove(parsed, goal)
    assert crl.check(one.to_json()).valid


@settings(max_examples=25)
@given(strategies.positive_programs(), st.data())
def test_goal_directed_ranks_are_the_reference_stages(pair, data):
    program, text, _, goal, _ = _drawn(pair, data)
    try:
        stages = ref.stages(program, max_steps=BUDGET)
    except ref.TooLarge:
        reject()
    _check_goal_directed(text, goal, stages)


TC = """
edge(1, 2). edge(2, 3). edge(3, 1). edge(3, 0). edge(5, 6). edge(6, 7). edge(7, 5). edge(8, 1).
path(X, Y) :- edge(X, Y).
path(X, Z) :- path(X, Y), edge(Y, Z).
"""


def _proves_like_full(text: str, goal: str, every: bool = False):
    parsed = crl.parse(text, "case.crl")
    directed, full = api.prove(parsed, goal, every=every), api.prove(parsed, goal, every=every, full=True)
    assert [p.goal.args for p in directed.proofs] == [p.goal.args for p in full.proofs]
    assert [p.height for p in directed.proofs] == [p.height for p in full.proofs]
    for proof in directed.proofs:
        result = crl.check(proof.to_json())
        assert result.valid, result.message
    assert full.evaluation == "full evaluation: asked for"
    return directed


def test_a_goal_with_a_constant_derives_only_its_cone_of_facts():
    parsed = crl.parse(TC)
    magic, keep, kept = _relevant_model(parsed, goal_atom("path(1, 0)"))
    assert keep["path"] == {(1, y) for y in (0, 1, 2, 3)}
    assert kept.count("path") == 4 < crl.evaluate(parsed).count("path")
    assert _proves_like_full(TC, "path(1, 0)").evaluation == "goal-directed"
    _proves_like_full(TC, "path(X, 0)")
    _proves_like_full(TC, "path(5, X)", every=True)


def test_the_other_recursion_passes_the_binding_the_other_way():
    text = TC.replace("path(X, Y), edge(Y, Z)", "edge(X, Y), path(Y, Z)")
    magic, keep, _ = _relevant_model(crl.parse(text), goal_atom("path(X, 0)"))
    assert keep["path"] == {(x, 0) for x in (1, 2, 3, 8)}
    _proves_like_full(text, "path(8, 0)")
    _proves_like_full(text, "path(X, 0)", every=True)


def test_a_negated_derived_predicate_is_evaluated_in_full():
    text = TC + "node(X) :- edge(X, _). far(X) :- node(X), not path(1, X). near(X) :- path(X, 1), far(X).\n"
    magic = transform(crl.parse(text), [goal_atom("near(8)")])
    assert magic.full == {"path": "negated"}
    assert "path" not in magic.adorned and set(magic.adorned) == {"near", "far", "node"}
    proved = _proves_like_full(text, "near(8)")
    assert proved.evaluation == "goal-directed; evaluated in full: path (negated)"
    _proves_like_full(text, "far(X)", every=True)
    with pytest.raises(UsageError, match="not derivable"):
        api.prove(crl.parse(text), "near(5)")


def test_comparisons_wait_for_their_inputs_and_head_arithmetic_is_tested():
    text = """
    step(0, 1). step(1, 2). step(2, 3). step(3, 4).
    n(0).
    n(K + 1) :- n(K), K < 6.
    next(X, Y) :- Y = X + 1, Y != 3, n(X), step(X, Y).
    far(X, Y) :- next(X, Y).
    far(X, Z) :- far(X, Y), Y < 5, next(Y, Z).
    succ(X, X + 1) :- step(X, _).
    """
    for goal in ("n(4)", "far(0, X)", "far(X, 4)", "next(1, 2)", "far(0, 2)", "succ(X, 3)"):
        _proves_like_full(text, goal, every=True)
    magic = transform(crl.parse(text), [goal_atom("succ(X, 3)")])
    assert "succ_fb(X, X + 1) :- magic_succ_fb(V0), step(X, _1), V0 = X + 1." in magic.text()
    for goal in ("far(2, 4)", "succ(X, a)"):
        with pytest.raises(UsageError, match="not derivable"):
            api.prove(crl.parse(text), goal)


def test_input_facts_of_a_derived_predicate_and_chains_of_goals():
    text = TC + "path(9, 1).\n"
    _proves_like_full(text, "path(9, 0)")
    _proves_like_full(text, "path(X, 3)", every=True)
    parsed = crl.parse(text)
    chain = api.prove(parsed, "path(9, 2); path(1, 0)")
    assert chain.evaluation == "goal-directed"
    assert crl.check(chain.to_json()).valid
    assert chain.proofs[0].height == api.prove(parsed, "path(9, 2); path(1, 0)", full=True).proofs[0].height


def test_fresh_names_do_not_clash_with_the_program_s():
    text = TC + "path_bb(1, 1). magic_path_bb(1). q(X) :- path_bb(X, X), magic_path_bb(X).\n"
    magic = transform(crl.parse(text), [goal_atom("path(1, 0)")])
    assert "path_bb_" in magic.program.arities and "magic_path_bb_" in magic.program.arities
    _proves_like_full(text, "path(1, 0)")
    _proves_like_full(text, "q(1)")


def test_without_a_constant_or_on_another_engine_it_evaluates_in_full():
    parsed = crl.parse(TC)
    assert api.prove(parsed, "path(X, 0)").evaluation == \
        "full evaluation: the rules of path ask for every path fact (path_ff): nothing to leave out"
    assert api.prove(parsed, "path(X, Y)").evaluation == "full evaluation: the goal path(X, Y) has no constant"
    assert transform(parsed, [goal_atom("edge(1, X)")]).reason == "edge is an input predicate, nothing to derive"
    assert api.prove(parsed, "path(X, Y); path(1, Y)").evaluation.startswith("full evaluation")
    assert api.prove(parsed, "path(2, 0); path(1, Y)").evaluation == "goal-directed"
    pytest.importorskip("duckdb")
    assert api.prove(parsed, "path(1, 0)", engine="duckdb").evaluation == "full evaluation: the duckdb engine"


def test_too_many_binding_patterns_fall_back_to_full_evaluation():
    from crl.program import magic

    # r's arguments rotate and a constant joins at each step: every pattern of bound positions is reachable.
    text = "e(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11).\n" + "r(A, B, C, D, E, F, G, H, I, J, K) :- e(A, B, C, D, E, F, G, H, I, J, K).\n"
    text += "r(A, B, C, D, E, F, G, H, I, J, K) :- r(B, C, D, E, F, G, H, I, J, K, A).\n"
    text += "r(A, B, C, D, E, F, G, H, I, J, K) :- r(A, B, C, D, E, F, G, H, I, J, Z), e(_, _, _, _, _, _, _, _, _, _, Z), K = 1.\n"
    text += "top(A) :- r(A, B, C, D, E, F, G, H, I, J, K).\n"
    parsed = crl.parse(text)
    got = transform(parsed, [goal_atom("top(1)")])
    assert got.program is not None and len(got.adorned["r"]) > 11
    old, magic.MAX_PATTERNS = magic.MAX_PATTERNS, 5
    try:
        assert "binding patterns" in transform(parsed, [goal_atom("top(1)")]).reason
        assert _proves_like_full(text, "top(1)").evaluation.startswith("full evaluation")
    finally:
        magic.MAX_PATTERNS = old


def test_the_command_line_shows_the_transformation_and_proves_either_way(tmp_path, capsys):
    program = tmp_path / "tc.crl"
    program.write_text(TC)
    assert cli.main(["show", "magic", "path(1, 0)", str(program)]) == 0
    shown = capsys.readouterr().out
    assert "magic_path_bb(1,0)." in shown and "path_bf(X, Z) :- magic_path_bf(X), path_bf(X, Y), edge(Y, Z)." in shown
    outputs = []
    for extra in ([], ["--full"]):
        out = tmp_path / f"proof{len(outputs)}.json"
        assert cli.main(["prove", "path(1, 0)", str(program), "-o", str(out), *extra]) == 0
        assert cli.main(["check", str(out)]) == 0
        outputs.append(out.read_text())
    assert outputs[0] == outputs[1]
    capsys.readouterr()
    assert cli.main(["show", "magic", str(program)]) == 2
    assert "needs a goal and a file" in capsys.readouterr().err
