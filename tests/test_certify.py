"""Certificates for "not derivable", "unsolvable" and "shortest": they check when the claim holds, and every
forged or tampered one is rejected, on generated programs and worlds against independent references."""

from __future__ import annotations

import copy
import itertools
import json
import random
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, note, settings

import crl
from crl import checker
from crl.checker import ProofFormatError
from crl.proof import certify

sys.path.insert(0, str(Path(__file__).parent))
import bfs_reference  # noqa: E402
import gridgen  # noqa: E402
import reference  # noqa: E402
import strategies  # noqa: E402

WORLDS = Path(__file__).resolve().parents[1] / "worlds"
EXAMPLE = """
edge(a, b). edge(b, c). edge(c, d). node(a). node(e).
path(X, Y) :- edge(X, Y).
path(X, Z) :- path(X, Y), edge(Y, Z).
sink(X) :- node(X), not edge(X, _).
far(X) :- node(X), X != a, not path(a, X).
near(X) :- node(X), not far(X).
"""


def forged(program, goal: tuple[str, tuple], model: dict) -> dict:
    """A not-derivable certificate claiming `goal` is not derivable, listing `model` (pred -> set of tuples)."""
    pred, args = goal
    arity = len(args)
    absent = f"{pred}({', '.join(['zz_absent_constant'] * arity)})" if arity else None
    data = certify.not_derivable(program, absent) if absent else None
    if data is None:  # a 0-ary goal: borrow the cone's shape from the program itself
        data = {"format": "crl-certificate", "version": 1, "kind": "not-derivable",
                "program": certify.program_json(program), "program_sha256": certify.program_digest(program),
                "inputs": {p: [list(r) for r in program.facts.get(p, ())] for p in program.strata.cone([pred])}}
    data["goal"] = {"pred": pred, "args": list(args)}
    data["model"] = {p: [list(r) for r in model.get(p, ())] for p in program.strata.cone([pred]) & program.derived()}
    return data


def test_a_goal_not_derivable_has_a_certificate_that_checks():
    program = crl.parse(EXAMPLE, "example.crl")
    for goal, shown in [("path(d, a)", "path(d,a)"), ("far(a)", "far(a)"), ("near(e)", "near(e)"),
                        ("sink(a)", "sink(a)"), ("path(X, X)", "path(X,X)"), ("path(e, _)", "path(e,_1)")]:
        result = checker.check(json.dumps(certify.not_derivable(program, goal)))
        assert result.valid, (goal, result.message)
        assert result.message.startswith(f"valid: not derivable: {shown}: "), result.message
    with pytest.raises(crl.CrlError, match="path\\(a,b\\) is derivable"):
        certify.not_derivable(program, "path(a, X)")


def test_a_closed_superset_of_the_model_is_accepted_and_a_goal_inside_it_is_not():
    program = crl.parse(EXAMPLE, "example.crl")
    data = certify.not_derivable(program, "path(d, a)")
    data["model"]["path"].append(["d", "d"])  # still closed: nothing extends from d
    assert checker.check(data).valid
    data["goal"] = {"pred": "path", "args": ["d", "d"]}
    assert checker.check(data).message == "invalid: the goal is listed: path(d,d)"


def test_a_negated_predicate_must_be_listed_exactly_not_as_a_superset():
    # far(e) holds: path(a, e) is not derivable. Listing path(a, e) too is a closed superset of path, and under it
    # `not path(a, e)` fails, so far(e) would look underivable; the checker must recompute path exactly instead.
    program = crl.parse(EXAMPLE, "example.crl")
    model = crl.evaluate(program).relations()
    model["path"] = model["path"] | {("a", "e")}
    model["far"] = set()
    result = checker.check(forged(program, ("far", ("e",)), model))
    assert result.message == ("invalid: path is negated in the cone, so its model must be exact, but the certificate "
                              "lists path(a,e), which is not in it"), result.message


def test_tampered_certificates_are_rejected_with_a_reason():
    program = crl.parse(EXAMPLE, "example.crl")
    good = certify.not_derivable(program, "path(d, a)")
    cases = {
        "the model is not closed: rule 1 derives path(a,c)": lambda d: d["model"]["path"].remove(["a", "c"]),
        "the embedded program does not match its digest": lambda d: d["program"]["rules"].pop(),
        "the certificate lacks the input facts of edge": lambda d: d["inputs"].pop("edge"),
        "the model does not list path": lambda d: d["model"].pop("path"),
        "the model lists far, which is not a derived predicate of the cone": lambda d: d["model"].update(far=[]),
    }
    for reason, tamper in cases.items():
        data = copy.deepcopy(good)
        tamper(data)
        result = checker.check(data)
        assert not result.valid and result.message.startswith(f"invalid: {reason}"), (reason, result.message)


@pytest.mark.parametrize("content, message", [
    ({"version": 2}, "version: unsupported version 2"),
    ({"kind": "maybe"}, 'kind: expected "not-derivable", "shortest" or "segments"'),
    ({"extra": 1}, 'top level: unexpected field "extra"'),
    ({"model": {"path": [["a", 1.5]]}}, "1.5"),
])
def test_malformed_certificates_raise_a_format_error(content, message):
    data = certify.not_derivable(crl.parse(EXAMPLE, "example.crl"), "path(d, a)")
    data.update(content)
    with pytest.raises(ProofFormatError, match=message.replace("(", "\\(")):
        checker.check(data)


def _candidates(model: dict, pred: str, arity: int, rng: random.Random) -> list[tuple]:
    """Ground atoms of `pred` to ask about: its facts, and tuples of the model's constants that may not be."""
    constants = sorted({v for rows in model.values() for row in rows for v in row}, key=repr)[:6] or ["a"]
    tuples = list(itertools.product(constants, repeat=arity))
    rng.shuffle(tuples)
    return sorted(model.get(pred, set()), key=repr)[:4] + tuples[:6]


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.programs())
def test_certificates_agree_with_the_reference_and_forgeries_never_check(pair):
    data, text = pair
    note(text)
    try:
        expected = reference.evaluate(data, max_steps=300_000)
    except reference.TooLarge:
        return
    program = crl.parse(text, "generated.crl")
    model = crl.evaluate(program).relations()
    rng = random.Random(text)
    arity = {pred: a for pred, (a, _) in program.arities.items()}
    for pred in sorted(program.derived()):
        for args in _candidates(expected, pred, arity[pred], rng):
            holds = args in expected.get(pred, set())
            if not holds:
                goal = f"{pred}({', '.join(json.dumps(v) if isinstance(v, str) else str(v) for v in args)})" \
                    if args else pred
                result = checker.check(certify.not_derivable(program, goal))
                assert result.valid, (pred, args, result.message)
            # A forgery: the true model with the goal taken out, then random facts dropped or added.
            listed = {p: set(rows) - {args} if p == pred else set(rows) for p, rows in model.items()}
            for p in sorted(listed):
                rows = sorted(listed[p], key=repr)
                if rows and rng.random() < 0.3:
                    listed[p].discard(rng.choice(rows))
                if rows and rng.random() < 0.3:
                    listed[p].add(rng.choice(rows)[:-1] + (rng.choice(rows)[-1],) if rows[0] else ())
            listed[pred] = listed.get(pred, set()) - {args}
            result = checker.check(forged(program, (pred, args), listed))
            if result.valid:  # soundness: a valid certificate's goal is not in the perfect model
                assert not holds, (pred, args, result.message)
            elif not holds and listed == {p: set(r) for p, r in model.items()}:
                pytest.fail(f"the true model of a not-derivable goal was rejected: {result.message}")


def test_an_unsolvable_world_has_a_certificate_of_closed_reachable_states():
    program = crl.load(WORLDS / "unsolvable.crl")
    data = certify.unsolvable(program)
    result = checker.check(json.dumps(data))
    assert result.valid and result.message.startswith("valid: not derivable: plan_goal(X,Y,M): "), result.message
    states = data["model"]["at"]
    assert len(states) > 1
    data["model"]["at"] = states[:-1]  # one reachable state missing: some move leads out of the listed set
    assert "the model is not closed" in checker.check(data).message


def _world(seed: int) -> tuple[str, str]:
    map_text = gridgen.small_map(seed, lava=0.15 if seed % 3 == 2 else 0.0)
    lava = 'legend "~" lava.\nblocked(X, Y) :- lava(X, Y).\n' if seed % 3 == 2 else ""
    return gridgen.to_crl(map_text) + lava, map_text


@pytest.mark.parametrize("chunk", range(3))
def test_plans_of_generated_worlds_are_certified_shortest_or_unsolvable(chunk):
    kinds = set()
    for seed in range(chunk * 15, chunk * 15 + 15):
        text, map_text = _world(seed)
        blocked, no_move = bfs_reference.hooks_of(text, map_text)
        expected = bfs_reference.solve(map_text, blocked, no_move, legend={"~"})
        program = crl.parse(text, f"world{seed}.crl")
        plan = crl.plan(program)
        data = certify.shortest(plan) if plan.solvable else certify.unsolvable(program)
        result = checker.check(json.dumps(data))
        assert result.valid, (seed, map_text, result.message)
        kinds.add(data["kind"])
        if not expected.solvable:
            assert data["kind"] == "not-derivable"
            continue
        assert data["length"] == expected.length, (seed, map_text)
        assert f"first follows at depth {expected.length} of at" in result.message
        _tampered_layers_are_rejected(data, seed)
    assert kinds == {"not-derivable", "shortest"}


def _tampered_layers_are_rejected(data: dict, seed: int) -> None:
    length = data["length"]
    shorter = dict(data, length=length - 1, layers=data["layers"][:-1])
    assert "the goal does not follow from layers" in checker.check(shorter).message, seed
    if length >= 2:
        moved = copy.deepcopy(data)
        moved["layers"][-1].append(moved["layers"][-2].pop())
        message = checker.check(moved).message
        assert message.startswith(f"invalid: layer {length - 2} is not the states first reached"), (seed, message)
    renamed = copy.deepcopy(data)
    renamed["state"] = "plan_goal"
    assert not checker.check(renamed).valid, seed


def test_the_paper_plan_is_certified_shortest_and_a_longer_claim_is_not():
    plan = crl.plan(crl.load(WORLDS / "paper.crl"))
    data = certify.shortest(plan)
    result = checker.check(data)
    assert result.message.startswith("valid: shortest: plan_goal(X,Y,M) first follows at depth 17 of at ("), result
    # Layer 17, the states first reached after 17 moves (a state at depth d has a proof of height d + 1), holds a
    # goal state, so 18 is not the shortest.
    model = crl.evaluate(crl.load(WORLDS / "paper.crl"), goals=["plan_goal"])
    layer17 = sorted(list(s) for s in model.facts("at") if model.proof(certify.n.format_fact("at", s)).height == 18)
    longer = dict(data, length=18, layers=data["layers"] + [layer17])
    message = checker.check(longer).message
    assert message.startswith("invalid: ") and "the goal follows already from layers 0..17" in message, message


def test_the_api_certifies_and_checks_against_the_program(tmp_path):
    from crl import api

    program = crl.parse(EXAMPLE, "example.crl")
    data = api.certify_not_derivable(program, "path(d, a)")
    assert api.check_certificate(data, program).valid
    other = crl.parse(EXAMPLE + "edge(d, a).", "other.crl")
    assert api.check_certificate(data, other).message == \
        "invalid: the certificate's input facts of edge are not the given program's facts of edge"
    world = crl.load(WORLDS / "unsolvable.crl")
    assert api.check_certificate(api.certify_plan(world), world).message.startswith("valid: not derivable: ")
    paper = crl.load(WORLDS / "paper.crl")
    assert api.check_certificate(api.certify_plan(paper, crl.plan(paper)), paper).message.startswith(
        "valid: shortest: ")


@pytest.mark.parametrize("subgoals", ["has_key(a); has_key(b)", "at(7, 1); has_key(b)"])
def test_a_chained_plan_is_certified_shortest_segment_by_segment(subgoals):
    from crl import api
    from crl.planning.chain import plan_via

    program = crl.load(WORLDS / "paper.crl")
    via = plan_via(program, subgoals)
    data = api.certify_plan_via(program, subgoals, via)
    lengths = [segment.length for segment in via.segments]
    assert [part["length"] for part in data["segments"]] == lengths
    result = checker.check(json.dumps(data))
    assert result.message == (f"valid: segments: {len(lengths)} segments of {', '.join(map(str, lengths))} moves "
                              f"({sum(lengths)} in all), each shortest from where the previous one ended"), result
    elsewhere = copy.deepcopy(data)
    elsewhere["segments"][1]["inputs"]["at"] = data["segments"][0]["inputs"]["at"]  # restart at the start
    assert checker.check(elsewhere).message.startswith("invalid: segment 2: ")
    rules = data["segments"][1]["program"]["rules"]
    up = next(i for i, rule in enumerate(rules) if rule["text"].startswith("at(X, Y2, M2)"))
    for replaced in (3, up):  # a rule of reached/2, which the states do not use, and the move up
        forged = copy.deepcopy(data)
        segment = forged["segments"][1]
        segment["program"]["rules"][replaced] = dict(rules[replaced + 1], id=replaced)
        segment["program_sha256"] = checker.program_digest(segment["program"])
        message = checker.check(forged).message
        assert message.startswith("invalid: segment 2: "), message


def test_the_cli_writes_and_checks_certificates(tmp_path, capsys):
    from crl import cli

    source = tmp_path / "example.crl"
    source.write_text(EXAMPLE)
    cert = tmp_path / "cert.json"
    assert cli.main(["prove", "path(d, a)", str(source), "--certify", "-o", str(cert)]) == 1
    assert "not derivable" in capsys.readouterr().err
    assert cli.main(["check", str(cert), "--program", str(source)]) == 0
    assert capsys.readouterr().out.startswith("valid: not derivable: path(d,a): ")
    assert cli.main(["prove", "path(d, a)", str(source), "--certify"]) == 2  # no -o for the certificate
    capsys.readouterr()
    for world, subgoals, verdict, code in [("paper.crl", None, "valid: shortest: ", 0),
                                           ("unsolvable.crl", None, "valid: not derivable: plan_goal", 1),
                                           ("paper.crl", "has_key(a); has_key(b)", "valid: segments: 3 ", 0)]:
        args = ["plan", str(WORLDS / world), "--certify", str(cert)] + (["--via", subgoals] if subgoals else [])
        assert cli.main(args) == code
        capsys.readouterr()
        assert cli.main(["check", str(cert)]) == 0
        assert capsys.readouterr().out.startswith(verdict)
    cert.write_text('{"format": "crl-certificate", "version": 1, "kind": "shortest"}')
    assert cli.main(["check", str(cert)]) == 2
    assert 'missing field "goal"' in capsys.readouterr().err


def test_the_cli_exports_a_proof_to_coq(tmp_path, capsys):
    from crl import cli

    source = tmp_path / "example.crl"
    source.write_text(EXAMPLE)
    proof, coq = tmp_path / "proof.json", tmp_path / "Proof.v"
    assert cli.main(["prove", "far(e)", str(source), "-o", str(proof)]) == 0
    assert cli.main(["export", "coq", str(proof), "-o", str(coq)]) == 0
    text = coq.read_text()
    assert text.count("\nAxiom naf_") == 1 and text.rstrip().endswith("Print Assumptions goal.")
    proof.write_text("{}")
    capsys.readouterr()
    assert cli.main(["export", "coq", str(proof)]) == 2
    assert capsys.readouterr().err.startswith("error: ")
