"""The contract with a user (issue 11): input is never silently ignored or misread, misuse of the
library is a CrlError with a code, and crl never writes a proof its own checker rejects.

Grouped by the issue's item numbers; each test failed before its fix.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import crl
from crl import cli
from crl.program import parse_query
from crl.grid import Simulator

ROOT = Path(__file__).resolve().parent.parent
GRAPH = str(ROOT / "examples" / "graph.crl")
PAPER = ROOT / "worlds" / "paper.crl"


@pytest.fixture(scope="module")
def model():
    return crl.evaluate(crl.load(GRAPH))


def _code(call) -> str:
    with pytest.raises(crl.CrlError) as info:
        call()
    return info.value.code


# 7. Text after the first '.' of a query is an error naming the rest.

@pytest.mark.parametrize("text", ["path(a, X). edge(Y, Z).", "path(a, X). path(b, Y)", "?- path(a, X). ?- edge(a, Y)."])
def test_7_a_second_query_is_an_error_pointing_at_it(model, text):
    with pytest.raises(crl.CrlError) as info:
        model.query(text)
    assert info.value.code == "usage_error"
    rest = text.split(". ", 1)[1].rstrip(".")
    span = info.value.span
    assert span.source.text[span.col - 1:] == rest
    assert "ignored" in info.value.message


def test_7_parse_query_and_run_refuse_two_queries(capsys):
    with pytest.raises(crl.CrlError):
        crl.parse_query("path(a, X). path(b, Y).")
    assert cli.main(["run", GRAPH, "-q", "path(a, X). path(b, Y)."]) == 2
    assert "1:13" in capsys.readouterr().err


def test_7_one_query_with_or_without_its_period_still_works(model):
    assert model.query("path(a, X).") == model.query("path(a, X)") == model.query("?- path(a, X).")
    assert model.query("path(a, X)")


# 8. Wrong arity and unknown predicates in goals are errors everywhere, as in queries.

@pytest.mark.parametrize("goal, code", [("path(a)", "arity_mismatch"), ("path(a, b, c)", "arity_mismatch"),
                                        ("nosuch(X)", "unknown_predicate"), ("Path(a, b)", "unknown_predicate")])
def test_8_goals_and_queries_agree(model, goal, code):
    assert _code(lambda: model.proof(goal)) == code
    assert _code(lambda: model.all_proofs(goal)) == code
    assert _code(lambda: model.query(goal)) == code


@pytest.mark.parametrize("argv", [["prove", "path(a)", GRAPH], ["explain", GRAPH, "--goal", "path(a)"],
                                  ["prove", "nosuch(a)", GRAPH], ["run", GRAPH, "-q", "nosuch(X)"]])
def test_8_the_cli_exits_2_naming_the_problem(argv, capsys):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "arity_mismatch" in err or "unknown_predicate" in err


def test_8_a_goal_that_is_merely_false_is_still_not_derivable(model):
    assert _code(lambda: model.proof("path(d, a)")) == "not_derivable"


# 11. A plan that does not replay to a goal is never reported solvable.

@pytest.mark.parametrize("extra, where", [("start(3,1).", "start"), ("at(3,1,0).", "at"),
                                          ("floor(X, Y) :- wall(X, Y).", "floor")])
def test_11_facts_clashing_with_the_grid_are_world_errors_at_their_position(extra, where, tmp_path, capsys):
    path = tmp_path / "w.crl"
    path.write_text(PAPER.read_text() + "\n" + extra + "\n")
    line = path.read_text().splitlines().index(extra) + 1
    with pytest.raises(crl.CrlError) as info:
        crl.load(path)
    assert info.value.code == "world_error" and info.value.span.line == line and where in info.value.message
    assert cli.main(["plan", str(path)]) == 2
    assert f"w.crl:{line}:1" in capsys.readouterr().err


def test_11_rules_that_move_the_start_are_a_plan_mismatch_not_a_plan():
    world = crl.parse("at(X2, Y, 0) :- start(X, Y), X2 = X + 2.\ngrid {\n#######\n#S...G#\n#######\n}\n")
    with pytest.raises(crl.CrlError) as info:
        crl.plan(world)
    assert info.value.code == "plan_mismatch"


def test_11_every_shipped_world_still_plans():
    for path in sorted((ROOT / "worlds").glob("*.crl")):
        result = crl.plan(crl.load(path))
        assert not result.solvable or (result.replay.reached_goal and not result.replay.invalid), path


# 12. A legend character mapped twice is an error naming both entries.

def test_12_duplicate_legend_character():
    text = 'legend "~" lava.\nlegend "~" mud.\ngrid {\n#S~G#\n}\n'
    with pytest.raises(crl.CrlError) as info:
        crl.parse(text, "w.crl")
    error = info.value
    assert error.code == "world_error" and error.span.line == 2
    assert [span.line for _, span in error.notes] == [1]


# 15. Every proof crl writes, the checker accepts: the format's limits are enforced at load and evaluation.

def _sum_rule(terms: int) -> str:
    return "n(1). m(Y) :- n(X), Y = " + " + ".join(["X"] * terms) + "."


def test_15_an_expression_deeper_than_the_format_is_refused_at_its_rule():
    with pytest.raises(crl.CrlError) as info:
        crl.parse(_sum_rule(102), "deep.crl")
    assert info.value.code == "too_complex" and info.value.span.line == 1 and info.value.span.col == 7


def test_15_the_deepest_expression_allowed_proves_and_checks():
    model = crl.evaluate(crl.parse(_sum_rule(101)))
    assert model.facts("m") == {(101,)}
    assert crl.check(model.proof("m(Y)").to_json()).valid


def test_15_integers_outgrowing_the_format_stop_evaluation_at_the_rule(tmp_path, capsys):
    text = "n(0, 1).\nn(K, Y) :- n(J, X), K = J + 1, Y = X * 1000000000000, J < 400.\n"
    with pytest.raises(crl.CrlError) as info:
        crl.evaluate(crl.parse(text, "big.crl"))
    assert info.value.code == "integer_too_large" and info.value.span.line == 2
    (tmp_path / "big.crl").write_text(text)
    assert cli.main(["prove", "n(400, X)", str(tmp_path / "big.crl"), "-o", str(tmp_path / "big.json")]) == 2
    assert "big.crl:2:1" in capsys.readouterr().err and not (tmp_path / "big.json").exists()
    # Bounded below the limit, the same program proves, and its proof checks.
    model = crl.evaluate(crl.parse(text.replace("J < 400", "J < 300")))
    proof = model.proof("n(300, X)")
    assert crl.check(json.loads(json.dumps(proof.to_json()))).valid


def test_15_an_intermediate_value_too_large_for_a_proof_is_refused_when_the_proof_is_written():
    model = crl.evaluate(crl.parse("n(" + "9" * 3000 + "). m(Z) :- n(X), Y = X * X, Z = Y mod 7."))
    with pytest.raises(crl.CrlError) as info:
        model.proof("m(Z)").to_json()
    assert info.value.code == "integer_too_large"


def test_15_crl_and_the_checker_share_the_limits():
    from crl.checker import schema
    from crl.program import arith

    assert (arith.MAX_DIGITS, arith.MAX_DEPTH) == (schema.MAX_DIGITS, schema.MAX_DEPTH)


# 16. Values a proof cannot carry are refused at the door, with their position.

@pytest.mark.parametrize("rows, where", [([("a",), ("\ud800",)], "rows[1][0]"), ([(1,), (10**5000,)], "rows[1][0]"),
                                         ([("a", 1.5)], "rows[0][1]")])
def test_16_add_facts_refuses_values_a_proof_cannot_carry(rows, where):
    program = crl.parse("q(X) :- p(X).") if len(rows[0]) == 1 else crl.parse("q(X) :- p(X, _).")
    with pytest.raises(crl.CrlError) as info:
        program.add_facts("p", rows)
    assert info.value.code == "bad_value" and where in info.value.message
    assert program.facts.get("p", set()) == set()  # nothing added from a refused call


def test_16_the_largest_integer_allowed_proves_and_checks():
    program = crl.parse("q(X) :- p(X).")
    program.add_facts("p", [(10**4300 - 1,)])
    model = crl.evaluate(program)
    assert crl.check(model.proof("q(X)").to_json()).valid


def test_16_text_with_a_lone_surrogate_is_refused_and_its_error_prints():
    with pytest.raises(crl.CrlError) as info:
        crl.parse('p("\ud800").')
    str(info.value).encode("utf-8")  # the message itself must be printable


# 17. Misuse is a CrlError with a code and a hint, never a raw Python error.

class _Name(str):
    pass


MISUSE = {
    "parse(None)": lambda m: crl.parse(None),
    "parse(list)": lambda m: crl.parse(["p(a)."]),
    "load(None)": lambda m: crl.load(None),
    "add_facts(None)": lambda m: crl.parse("q(X) :- edge(X, _).").add_facts("edge", None),
    "str subclass": lambda m: crl.parse("q(X) :- p(X).").add_facts("p", [(_Name("a"),)]),
    "stop_when list": lambda m: crl.evaluate(m.program, stop_when=["path"]),
    "proof(None)": lambda m: m.proof(None),
    "query(None)": lambda m: m.query(None),
    "parse_query(None)": lambda m: crl.parse_query(None),
    "proof(conjunction)": lambda m: m.proof(parse_query("path(a, X), edge(X, Y)")),
    "contains(None)": lambda m: m.contains("path", None),
    "check(program=text)": lambda m: crl.check(m.proof("path(a, b)").to_json(), program="path(a, b)."),
    "plan(None)": lambda m: crl.plan(None),
    "plan(path)": lambda m: crl.plan(str(PAPER)),
    "plan(model)": lambda m: crl.plan(m),
}


@pytest.mark.parametrize("name", sorted(MISUSE))
def test_17_misuse_is_a_crl_error_with_a_code(model, name):
    with pytest.raises(crl.CrlError) as info:
        MISUSE[name](model)
    assert info.value.code in ("usage_error", "bad_value")
    assert info.value.hint or "got" in info.value.message


def test_17_a_one_atom_query_object_is_accepted_as_a_goal(model):
    assert model.proof(parse_query("path(a, d)")).goal.fact == "path(a,d)"


def test_17_plan_of_a_path_hints_at_load():
    with pytest.raises(crl.CrlError) as info:
        crl.plan(str(PAPER))
    assert "crl.load" in info.value.hint


# 18. Odd arguments are refused rather than read some other way.

@pytest.mark.parametrize("kwargs, code", [({"goals": [1]}, "usage_error"), ({"goals": ["nosuch"]}, "unknown_predicate"),
                                          ({"proofs": "no"}, "usage_error"), ({"goals": 5}, "usage_error")])
def test_18_evaluate_refuses_odd_arguments(model, kwargs, code):
    assert _code(lambda: crl.evaluate(model.program, **kwargs)) == code


def test_18_a_bare_string_goal_is_one_name(model):
    assert crl.evaluate(model.program, goals="path").scope == crl.evaluate(model.program, goals=["path"]).scope


def test_18_strings_are_not_rows(model):
    assert _code(lambda: model.contains("path", "ab")) == "usage_error"
    program = crl.parse("m(X) :- n(X).")
    assert _code(lambda: program.add_facts("n", "ab")) == "usage_error"
    assert program.facts.get("n", set()) == set()


def test_18_simulator_needs_a_world():
    assert _code(lambda: Simulator(None)) == "usage_error"


# Also: wording.

def test_wording_a_fault_in_a_query_names_the_query(model):
    with pytest.raises(crl.CrlError) as info:
        model.query("path(a, X), Y = X + 1")
    assert "in the query" in info.value.message and "in the rule" not in info.value.message


def test_wording_a_map_without_a_goal_says_so():
    result = crl.plan(crl.parse("grid {\n####\n#S.#\n####\n}\n"))
    assert not result.solvable and "no goal cell" in result.explanation


def test_wording_one_cell_one_move_one_step():
    from crl.planning.plan import describe

    unsolvable = crl.plan(crl.parse("grid {\n#####\n#S#G#\n#####\n}\n"))
    assert "(1 cell)" in unsolvable.explanation
    text = describe(crl.plan(crl.parse("grid {\n####\n#SG#\n####\n}\n")))
    assert "total: 1 move," in text


def test_wording_a_segment_of_no_moves_and_the_first_subgoal():
    from crl.planning.chain import plan_via

    world = crl.parse("grid {\n#####\n#S.G#\n#####\n}\n")
    text = plan_via(world, "at(1, 1)").describe()
    assert "steps 1-0" not in text and "(0 moves)" in text and "no step" in text
    unreachable = plan_via(crl.parse("grid {\n#######\n#S.#.G#\n#######\n}\n"), "at(4, 1)")
    assert "segment 0" not in unreachable.plan.explanation
