"""Every proof the engine emits checks, has minimal height, and every tampered copy is rejected.

The checker (crl/checker) shares no code with the engine; these tests run the two against each
other on generated programs, and against mutations of valid proofs.
"""

from __future__ import annotations

import copy
import json
import random
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crl
from crl import checker, cli

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
import reference  # noqa: E402
import strategies  # noqa: E402

EXAMPLE = """
edge(a, b). edge(b, c). edge(c, d). edge(b, "New York"). node(a). node(e). w(a, 3). w(b, 4).
path(X, Y) :- edge(X, Y).
path(X, Z) :- path(X, Y), edge(Y, Z).
sink(X) :- node(X), not edge(X, _).
far(X) :- node(X), X != a, not path(a, X).
score(X, S) :- w(X, A), path(X, Y), w2(Y, B), S = A * 10 + B, S > 0.
w2(Y, B) :- w(Y, B).
w2(c, 7).
both(X, Y) :- path(X, Y), path(Y, Z), Z = d.
"""


def all_proofs(model, limit=None):
    out = []
    for pred in sorted(model.program.derived()):
        for args in sorted(model.facts(pred), key=str)[:limit]:
            out.append(_proof(model, pred, args))
    return out


def _proof(model, pred, args):
    from crl.proof import extract

    return extract(model, pred, args)


def test_every_proof_of_the_example_checks():
    model = crl.evaluate(crl.parse(EXAMPLE, "example.crl"))
    proofs = all_proofs(model)
    assert len(proofs) > 15
    kinds = set()
    for proof in proofs:
        result = crl.check(proof.to_json())
        assert result.valid, (proof.goal.fact, result.message)
        assert result.steps == proof.steps and result.axioms == proof.axioms
        kinds.add(result.constructive)
    assert kinds == {True, False}  # far/1 negates a derived predicate; nothing else does


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.programs())
def test_generated_proofs_check(pair):
    data, text = pair
    model = crl.evaluate(crl.parse(text, "generated.crl"))
    for proof in all_proofs(model, limit=6):
        result = crl.check(json.loads(json.dumps(proof.to_json())))
        assert result.valid, (text, proof.goal.fact, result.message)
        # A proof file as crl plan writes it (a line per node) holds the same JSON value.
        assert json.loads(crl.api.proof_file_text(proof.to_json())) == json.loads(json.dumps(proof.to_json()))


def _checks_or_refuses(text: str, extra=lambda model: []) -> int:
    """Every proof of every derived fact checks, or crl refuses the program with a CrlError naming a
    limit of the proof format: it never writes a proof its checker rejects. Returns the proofs checked."""
    try:
        model = crl.evaluate(crl.parse(text, "generated.crl"))
        proofs = all_proofs(model, limit=4) + extra(model)
        encoded = [proof.to_json() for proof in proofs]
    except crl.CrlError as exc:
        assert exc.code in ("too_complex", "integer_too_large"), (text, str(exc))
        return 0
    for proof, data in zip(proofs, encoded):
        result = crl.check(json.loads(json.dumps(data)))
        assert result.valid, (text, proof.goal.fact, result.message)
    return len(proofs)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(1, 130), st.sampled_from(["+", "-", "*", "band", "bor"]), st.booleans(), st.integers(-3, 3))
def test_long_expressions_check_or_are_refused(terms, op, grouped, seed):
    """Expressions near the format's depth limit (100): written flat (left-nested) or parenthesized to the right."""
    args = ["X" if i % 2 == 0 else str(seed) for i in range(terms)]
    expression = f" {op} ".join(args) if not grouped else \
        "".join(f"{a} {op} (" for a in args[:-1]) + args[-1] + ")" * (terms - 1)
    checked = _checks_or_refuses(f"n(2). n(-1). m(X, Y) :- n(X), Y = {expression}.")
    deep = terms - 1 > 100
    assert (checked == 0) == deep, (terms, op, grouped)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(2, 10**12), st.integers(1, 450), st.sampled_from(["X * M", "X + X", "X * X"]))
def test_growing_integers_check_or_are_refused(factor, bound, step):
    """Derived integers around the format's 4300 digits: every proof checks, or evaluation refuses them."""
    growth = step.replace("M", str(factor))
    text = f"n(0, {factor}).\nn(K, Y) :- n(J, X), K = J + 1, Y = {growth}, J < {bound}.\n"
    def last(model):  # the fact of the largest integer: the proof most likely to outgrow the format
        k = max(k for k, _ in model.facts("n"))
        return [_proof(model, "n", next(row for row in model.facts("n") if row[0] == k))]

    _checks_or_refuses(text, last)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.positive_programs())
def test_proof_height_is_the_stage_a_fact_first_appears(pair):
    data, text = pair
    stages = reference.stages(data)
    model = crl.evaluate(crl.parse(text, "generated.crl"))
    for (pred, args), stage in stages.items():
        if stage == 0 and model.provenance(pred, args) is None:
            continue
        assert _proof(model, pred, args).height == stage, (text, pred, args)


def test_deep_proofs_need_no_recursion():
    # 20,000 steps, 20 times Python's recursion limit (which nothing raises: asserted below), so that evaluation,
    # extraction, the JSON and the checker recursing once per step fail with RecursionError; 100,000 steps
    # caught the same and took five times as long, most of it in the checker.
    n = 20_000
    program = crl.parse("r(X) :- s(X). r(Y) :- r(X), e(X, Y).")
    program.add_facts("s", [(0,)])
    program.add_facts("e", [(i, i + 1) for i in range(n)])
    model = crl.evaluate(program)
    proof = _proof(model, "r", (n,))
    assert proof.height == n + 1 and proof.steps == n + 1
    assert "valid" == crl.check(proof.to_json()).message.split(":")[0]
    assert sys.getrecursionlimit() * 10 <= n


# Tampering ---------------------------------------------------------------------------------------------------

def _constants(value):
    return value + 1 if type(value) is int else value + "_x"


def mutants(data: dict, rng: random.Random):
    """(description, mutated proof) for every kind of tampering, at several places."""
    nodes = data["nodes"]
    rule_nodes = [i for i, node in enumerate(nodes) if "rule" in node]
    axiom_nodes = [i for i, node in enumerate(nodes) if node.get("axiom")]

    def edit(description, fn):
        mutated = copy.deepcopy(data)
        if fn(mutated) is not False and mutated != data:
            yield description, mutated

    for i in rule_nodes + axiom_nodes:
        if nodes[i]["fact"]["args"]:
            def change_fact(d, i=i):
                args = d["nodes"][i]["fact"]["args"]
                k = rng.randrange(len(args))
                args[k] = _constants(args[k])
            yield from edit(f"conclusion of node {i}", change_fact)
    for k, axiom in enumerate(data["axioms"]):
        if axiom["args"]:
            def change_axiom(d, k=k):
                d["axioms"][k]["args"][0] = _constants(d["axioms"][k]["args"][0])
            yield from edit(f"axiom {k}", change_axiom)
    for i in rule_nodes:
        node = nodes[i]
        for var in node["subst"]:
            def change_subst(d, i=i, var=var):
                d["nodes"][i]["subst"][var] = _constants(d["nodes"][i]["subst"][var])
            yield from edit(f"subst {var} of node {i}", change_subst)
        if node["premises"]:
            yield from edit(f"drop a premise of node {i}", lambda d, i=i: d["nodes"][i]["premises"].pop())
            yield from edit(f"point a premise of node {i} at itself or later",
                            lambda d, i=i: d["nodes"][i]["premises"].__setitem__(0, i))
        yield from edit(f"add a premise to node {i}", lambda d, i=i: d["nodes"][i]["premises"].append(0))
        if len(set(map(lambda p: json.dumps(nodes[p]["fact"]), node["premises"]))) > 1:
            yield from edit(f"swap premises of node {i}", lambda d, i=i: d["nodes"][i]["premises"].reverse())
        if len(data["program"]["rules"]) > 1:
            def change_rule(d, i=i):
                d["nodes"][i]["rule"] = (d["nodes"][i]["rule"] + 1) % len(d["program"]["rules"])
            yield from edit(f"rule reference of node {i}", change_rule)
        if node["checks"]:
            def falsify(d, i=i):
                d["nodes"][i]["checks"][0]["right"] = _constants(d["nodes"][i]["checks"][0]["right"])
            yield from edit(f"builtin result of node {i}", falsify)
    for r, rule in enumerate(data["program"]["rules"]):
        if any(node.get("rule") == r for node in nodes) and rule["body"]:
            def change_body(d, r=r):
                d["program"]["rules"][r]["body"].pop()
            yield from edit(f"body of rule {r} (digest kept)", change_body)

            def change_body_and_digest(d, r=r):
                d["program"]["rules"][r]["body"].pop()
                d["program_sha256"] = crl.proof.encode.digest(d["program"])
            yield from edit(f"body of rule {r} (digest recomputed)", change_body_and_digest)
    yield from edit("goal", lambda d: d["goal"]["args"].append("extra"))
    yield from edit("drop the last node", lambda d: d["nodes"].pop())
    for pred, rows in data["extensions"].items():
        if rows:
            yield from edit(f"extension of {pred} loses a tuple", lambda d, pred=pred: d["extensions"][pred].pop())


def _valid_proofs():
    model = crl.evaluate(crl.parse(EXAMPLE, "example.crl"))
    return [p.to_json() for p in all_proofs(model)]


PROGRAM = crl.parse(EXAMPLE, "example.crl")


def test_every_mutant_is_rejected():
    import crl.proof.encode  # noqa: F401  (digest, for the mutants that recompute it)

    rng = random.Random(7)
    tried = 0
    world = crl.load(Path(__file__).resolve().parents[1] / "worlds" / "paper.crl")
    sources = [(PROGRAM, data) for data in _valid_proofs()]
    sources.append((world, crl.plan(world).proof.to_json()))  # bit masks, effects, negated inputs
    for program, data in sources:
        assert crl.check(data).valid
        for description, mutant in mutants(data, rng):
            tried += 1
            # A rule edited with its digest recomputed is a different, self-consistent program:
            # only checking against the program the user trusts (--program) can catch it.
            # So is an extension that loses a tuple the proof never looks at.
            trusted = program if "recomputed" in description or description.startswith("extension") else None
            result = crl.check(mutant, program=trusted)
            assert not result.valid, (description, data["goal"], result.message)
            assert result.message.startswith("invalid:"), result.message
    print(f"\n{tried} mutants tried")
    assert tried > 700


def test_a_mutant_rejected_through_the_cli_exits_1(tmp_path, capsys):
    data = next(d for d in _valid_proofs() if "rule" in d["nodes"][-1] and d["nodes"][-1]["premises"])
    mutant = copy.deepcopy(data)
    mutant["nodes"][mutant["nodes"][-1]["premises"][0]]["fact"]["args"][0] = "zzz"
    path = tmp_path / "proof.json"
    path.write_text(json.dumps(mutant))
    assert cli.main(["check", str(path)]) == 1
    out = capsys.readouterr().out
    assert out.startswith("invalid: step")


def test_with_program_an_axiom_the_program_lacks_is_rejected(tmp_path, capsys):
    source = tmp_path / "g.crl"
    source.write_text(EXAMPLE)
    model = crl.evaluate(crl.load(source))
    data = _proof(model, "path", ("a", "c")).to_json()
    path = tmp_path / "proof.json"
    path.write_text(json.dumps(data))
    assert cli.main(["check", str(path), "--program", str(source)]) == 0
    # A new axiom, used by a step: the proof stays internally valid but the program lacks it.
    forged = crl.parse(EXAMPLE.replace("edge(c, d).", "edge(c, d). edge(a, zz)."), str(source))
    forged_data = _proof(crl.evaluate(forged), "path", ("a", "zz")).to_json()
    assert crl.check(forged_data).valid
    path.write_text(json.dumps(forged_data))
    assert cli.main(["check", str(path), "--program", str(source)]) == 1
    assert "not a fact of the given program" in capsys.readouterr().out
    # Another program's rules are caught too.
    other = tmp_path / "other.crl"
    other.write_text(EXAMPLE.replace("path(X, Z) :- path(X, Y), edge(Y, Z).", "path(X, Z) :- edge(X, Y), path(Y, Z)."))
    path.write_text(json.dumps(data))
    assert cli.main(["check", str(path), "--program", str(other)]) == 1


@pytest.mark.parametrize("content", [
    b"", b"{", b"[]", b"null", b'{"format": "crl-proof"}', b'{"format": "crl-proof", "version": 99}',
    b"[" * 100_000 + b"]" * 100_000, b'{"format": "crl-proof", "version": 1, "nodes": "x"}',
    b"\xff\xfe garbage", ("9" * 5000).encode(),
])
def test_malformed_proof_files_exit_2_without_traceback(tmp_path, capsys, content):
    path = tmp_path / "proof.json"
    path.write_bytes(content)
    assert cli.main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "Traceback" not in err


def test_schema_violations_in_a_real_proof_exit_2(tmp_path, capsys):
    data = _valid_proofs()[0]
    bad = copy.deepcopy(data)
    bad["nodes"][0]["fact"]["args"] = [True]
    path = tmp_path / "proof.json"
    path.write_text(json.dumps(bad))
    assert cli.main(["check", str(path)]) == 2
    assert "Traceback" not in capsys.readouterr().err


def test_prove_writes_a_proof_file_that_checks(tmp_path, capsys):
    source = tmp_path / "g.crl"
    source.write_text(EXAMPLE)
    out = tmp_path / "proof.json"
    assert cli.main(["prove", "far(X)", str(source), "-o", str(out)]) == 0
    assert cli.main(["check", str(out)]) == 0
    assert "non-constructive" in capsys.readouterr().out
    assert checker.check(out.read_bytes()).valid


def test_negation_of_a_derived_zero_ary_atom_is_recomputed_right():
    # Found by test_generated_proofs_check: the checker's evaluator took the empty tuple, the one
    # fact of a 0-ary relation, for "no match", so `not p` held although p did.
    text = """edge(a, a). edge(a, alice). edge(b, a).
    path(X, Y) :- edge(X, Y), not r1(Y).
    p :- edge(X, Y).
    r1(X) :- edge(X, Y).
    r1(Y) :- r1(X), edge(X, Y), not p.
    """
    model = crl.evaluate(crl.parse(text))
    data = _proof(model, "path", ("a", "alice")).to_json()
    assert crl.check(data).valid
    forged = crl.evaluate(crl.parse(text.replace("p :- edge(X, Y).", "p :- edge(X, Y), X = zz.")))
    assert ("alice",) in forged.facts("r1")  # without p, r1 reaches alice ...
    # ... so a proof that claims path(a, alice) under that program must be rejected.
    forged_data = copy.deepcopy(data)
    forged_data["program"] = crl.proof.encode.program_json(forged.program)
    forged_data["program_sha256"] = crl.proof.encode.digest(forged_data["program"])
    result = crl.check(forged_data)
    assert not result.valid and "r1(alice)" in result.message
