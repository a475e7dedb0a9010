"""The proof checker (crl.checker): hand-made fixtures, hostile input, the command line, and its independence.

Fixtures live in tests/proofs/ (see its README): NAME.json with NAME.expected holding the start of the verdict.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import doctest
import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from crl.checker import ProofFormatError, Result, check, check_file, program_digest
from crl.checker import evaluate, kernel, schema, terms
from crl.checker.schema import Atom, Fact, Op, Rule, Var

ROOT = Path(__file__).resolve().parents[1]
PROOFS = ROOT / "tests" / "proofs"
CHECKER = ROOT / "crl" / "checker"
FIXTURES = sorted(PROOFS.glob("*.json"))
PATH_VALID = PROOFS / "path_valid.json"


def verdict(data) -> str:
    """The line `python -m crl.checker` would print for a proof (without the file name on errors)."""
    try:
        return check(data).message
    except ProofFormatError as err:
        return f"error: {err}"


def load(name: str) -> dict:
    return json.loads((PROOFS / f"{name}.json").read_text(encoding="utf-8"))


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "crl.checker", *args], capture_output=True, text=True,
                          encoding="utf-8", cwd=ROOT, timeout=120)


# ---- fixtures

@pytest.mark.parametrize("path", FIXTURES, ids=lambda p: p.stem)
def test_fixture_gives_its_expected_verdict(path):
    expected = path.with_suffix(".expected").read_text(encoding="utf-8").rstrip("\n")
    got = verdict(path.read_bytes())
    assert got.startswith(expected), f"\nexpected: {expected}\ngot:      {got}"
    assert "\n" not in got


def test_every_fixture_has_an_expectation_and_a_kind():
    proofs = {p.stem for p in PROOFS.glob("*.json")}
    expectations = {p.stem for p in PROOFS.glob("*.expected")}
    assert proofs == expectations
    for name in proofs:
        expected = (PROOFS / f"{name}.expected").read_text(encoding="utf-8")
        kind = "valid" if name.endswith("_valid") else "error" if name.startswith("malformed_") else "invalid"
        assert expected.startswith(f"{kind}: "), name


def test_the_documented_example_is_the_path_fixture():
    text = (ROOT / "docs" / "proof-format.md").read_text(encoding="utf-8")
    blocks = re.findall(r"<!-- example: tests/proofs/path_valid.json -->\n```json\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    assert json.loads(blocks[0]) == load("path_valid")
    assert check(blocks[0]).valid


def test_valid_result_fields():
    result = check_file(PATH_VALID)
    digest = program_digest(load("path_valid")["program"])
    assert result == Result(True, f"valid: path(a,d): 3 steps, 3 axioms, constructive, program sha256 {digest[:12]}…",
                            3, 3, True, digest)
    assert len(result.digest) == 64
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.valid = False


def test_invalid_result_still_describes_the_proof():
    result = check(load("path_premise_mismatch"))
    assert (result.valid, result.steps, result.axioms, result.constructive) == (False, 3, 3, True)
    assert result.message.startswith("invalid: step 3 path(a,c): premise 2 is edge(b,d)")


def test_str_bytes_and_dict_inputs_agree():
    text = PATH_VALID.read_text(encoding="utf-8")
    assert check(text) == check(text.encode("utf-8")) == check(json.loads(text)) == check_file(str(PATH_VALID))
    with pytest.raises(TypeError):
        check(PATH_VALID)


def test_negation_over_a_derived_predicate_is_non_constructive():
    result = check(load("negation_derived_valid"))
    assert result.valid and not result.constructive
    assert "non-constructive" in result.message


def test_negation_over_an_input_predicate_is_constructive():
    result = check(load("negation_input_valid"))
    assert result.valid and result.constructive


# ---- every small mutation of a valid proof is rejected

def _leaves(value, path=()):
    if isinstance(value, dict):
        for key, child in value.items():
            yield from _leaves(child, path + (key,))
    elif isinstance(value, list):
        for i, child in enumerate(value):
            yield from _leaves(child, path + (i,))
    else:
        yield path


def _containers(value, path=()):
    """Paths of every dict key and list element."""
    if isinstance(value, (dict, list)):
        for key in (value if isinstance(value, dict) else range(len(value))):
            yield path + (key,)
            yield from _containers(value[key], path + (key,))


def _changed(leaf):
    if leaf is True or leaf is False:
        return not leaf
    return leaf + 1 if type(leaf) is int else leaf + "x"


def _rejected(proof) -> bool:
    try:
        return not check(proof).valid
    except ProofFormatError:
        return True


def test_changing_any_leaf_of_a_valid_proof_is_rejected():
    base = load("path_valid")
    paths = list(_leaves(base))
    assert len(paths) > 60
    for path in paths:
        proof = copy.deepcopy(base)
        parent = proof
        for key in path[:-1]:
            parent = parent[key]
        parent[path[-1]] = _changed(parent[path[-1]])
        assert _rejected(proof), path


def test_deleting_any_field_or_element_of_a_valid_proof_is_rejected():
    base = load("path_valid")
    for path in _containers(base):
        proof = copy.deepcopy(base)
        parent = proof
        for key in path[:-1]:
            parent = parent[key]
        del parent[path[-1]]
        assert _rejected(proof), path


# ---- malformed input: ProofFormatError, exit 2, never a traceback

def _malformed_cases() -> dict:
    text = PATH_VALID.read_text(encoding="utf-8")
    deep = {"var": "X"}
    for _ in range(schema.MAX_DEPTH + 1):
        deep = {"op": "+", "args": [deep, 1]}
    proof = load("path_valid")
    proof["program"]["rules"][0]["head"]["args"][0] = deep
    proof["program_sha256"] = program_digest(proof["program"])
    return {
        "truncated": text[: len(text) // 2],
        "truncated at one byte": text[:1],
        "empty": "",
        "whitespace": "  \n",
        "not utf-8": b"\xff\xfe\xfa\x00\x01",
        "top-level list": "[]",
        "top-level string": '"proof"',
        "bool version": text.replace('"version": 1', '"version": true'),
        "future version": text.replace('"version": 1', '"version": 2'),
        "other format": text.replace('"crl-proof"', '"drat"'),
        "bool constant": text.replace('["a", "b"]', '["a", true]', 1),
        "null constant": text.replace('["a", "b"]', '["a", null]', 1),
        "float constant": text.replace('["a", "b"]', '["a", 2.5]', 1),
        "NaN constant": text.replace('["a", "b"]', '["a", NaN]', 1),
        "huge integer": text.replace('["a", "b"]', '["a", ' + "7" * 5000 + "]", 1),
        "nested arrays": "[" * 100_000 + "]" * 100_000,
        "nested arrays in a field": text.replace('"extensions": {}', '"extensions": ' + "[" * 100_000 + "]" * 100_000),
        "deep expression": json.dumps(proof),
        "missing field": text.replace('"goal"', '"gaol"'),
        "missing nodes": text.replace('"nodes"', '"steps"'),
        "duplicate key": text.replace('"version": 1', '"version": 1, "version": 1'),
        "string premise": text.replace('"premises": [0]', '"premises": ["x"]'),
        "negative id": text.replace('{"id": 0, "fact"', '{"id": -1, "fact"'),
        "duplicate id": text.replace('{"id": 2, "fact"', '{"id": 1, "fact"'),
        "lone surrogate": text.replace('["a", "b"]', '["a", "\\ud800"]', 1),
        "subst not an object": text.replace('"subst": {"X": "a", "Y": "b"}', '"subst": []'),
    }


MALFORMED = _malformed_cases()


@pytest.mark.parametrize("name", MALFORMED)
def test_malformed_input_raises_proof_format_error(name):
    with pytest.raises(ProofFormatError):
        check(MALFORMED[name])


def test_proof_format_error_is_a_value_error_naming_the_path():
    with pytest.raises(ValueError, match=r'^nodes\[1\]\.premises\[0\]: expected a node id \(integer\), got "x"$'):
        check(MALFORMED["string premise"])
    with pytest.raises(ProofFormatError, match=r"^program\.rules\[0\]\.head\.args\[0\]: expression nested deeper"):
        check(MALFORMED["deep expression"])


def test_hostile_dict_inputs_raise_proof_format_error():
    base = load("path_valid")
    mutations = [
        lambda p: p["axioms"][0]["args"].__setitem__(0, 10**5000),
        lambda p: p["nodes"][1]["subst"].__setitem__("X", True),
        lambda p: p["nodes"][1]["subst"].__setitem__(1, "a"),
        lambda p: p["nodes"][1].__setitem__("premises", (0,)),
        lambda p: p["nodes"][1]["fact"]["args"].__setitem__(0, float("inf")),
        lambda p: p.__setitem__("goal", p),
        lambda p: p.__setitem__("nodes", None),
        lambda p: p["nodes"][0].__setitem__("id", False),
    ]
    for mutate in mutations:
        proof = copy.deepcopy(base)
        mutate(proof)
        with pytest.raises(ProofFormatError):
            check(proof)


def _write(tmp_path, name: str) -> Path:
    data = MALFORMED[name]
    path = tmp_path / (re.sub(r"\W", "_", name) + ".json")
    path.write_bytes(data if isinstance(data, bytes) else data.encode("utf-8", "surrogatepass"))
    return path


@pytest.mark.parametrize("name", MALFORMED)
def test_main_exits_2_on_malformed_input(name, tmp_path, capsys):
    from crl.checker.__main__ import main

    path = _write(tmp_path, name)
    assert main([str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(f"error: {path}: ") and err.count("\n") == 1


@pytest.mark.parametrize("name", ["truncated", "nested arrays", "huge integer", "not utf-8"])
def test_cli_exits_2_on_malformed_input_without_traceback(name, tmp_path):
    path = _write(tmp_path, name)
    done = run_cli(str(path))
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith(f"error: {path}: ") and "Traceback" not in done.stderr


def test_cli_verdicts_and_usage():
    valid = run_cli(str(PATH_VALID))
    assert valid.returncode == 0 and valid.stdout.startswith("valid: path(a,d): 3 steps") and valid.stderr == ""
    invalid = run_cli(str(PROOFS / "path_premise_mismatch.json"))
    assert invalid.returncode == 1
    assert invalid.stdout == ("invalid: step 3 path(a,c): premise 2 is edge(b,d) but the rule instance needs edge(b,c); "
                              "by rule 1: path(X,Z) :- path(X,Y), edge(Y,Z).\n")
    missing = run_cli(str(PROOFS / "no_such_proof.json"))
    assert missing.returncode == 2 and "no_such_proof.json: cannot read" in missing.stderr
    assert "Traceback" not in missing.stderr
    assert run_cli().returncode == 2
    assert run_cli("--help").returncode == 0


def test_check_file_names_the_file(tmp_path):
    with pytest.raises(ProofFormatError, match="nowhere.json: cannot read"):
        check_file(tmp_path / "nowhere.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{", encoding="utf-8")
    with pytest.raises(ProofFormatError, match=r"bad\.json: not valid JSON"):
        check_file(bad)


# ---- the checker stands alone

@pytest.mark.parametrize("path", sorted(CHECKER.glob("*.py")), ids=lambda p: p.name)
def test_checker_imports_only_the_standard_library_and_itself(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            modules = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path.name}:{node.lineno}: relative import"
            modules = [node.module]
        else:
            continue
        for module in modules:
            if module == "crl.checker" or module.startswith("crl.checker."):
                continue
            top = module.split(".")[0]
            assert top != "crl" and top in sys.stdlib_module_names, f"{path.name}:{node.lineno} imports {module}"


def test_checker_modules_pass_their_doctests():
    import crl.checker

    for module in (crl.checker, schema, terms, evaluate, kernel):
        failed, attempted = doctest.testmod(module)
        assert failed == 0, module.__name__
    assert doctest.testmod(crl.checker).attempted > 0


# ---- the semantics, piece by piece

@pytest.mark.parametrize("op, a, b, expected", [
    ("/", 7, 2, 3), ("/", -7, 2, -3), ("/", 7, -2, -3), ("/", -7, -2, 3),
    ("mod", 7, 2, 1), ("mod", -7, 2, -1), ("mod", 7, -2, 1), ("mod", -7, -2, -1),
    ("bshl", 1, 63, 2**63), ("bshr", -8, 1, -4), ("band", 6, 3, 2), ("bor", 6, 3, 7), ("bxor", 6, 3, 5),
    ("+", 2**70, 1, 2**70 + 1), ("-", 1, 3, -2), ("*", -4, 5, -20),
])
def test_arithmetic(op, a, b, expected):
    assert terms.value(Op(op, (a, b)), {}) == expected


@pytest.mark.parametrize("term, message", [
    (Op("/", (1, 0)), "division by zero in 1 / 0"),
    (Op("mod", (1, 0)), "division by zero in 1 mod 0"),
    (Op("bshl", (1, 64)), "shift count 64 is outside 0..63 in 1 bshl 64"),
    (Op("bshr", (1, -1)), "shift count -1 is outside 0..63 in 1 bshr -1"),
    (Op("neg", ("a",)), "arithmetic on the symbol a in -a"),
    (Op("+", (1, Op("*", ("New York", 2)))), 'arithmetic on the symbol "New York" in "New York" * 2'),
])
def test_arithmetic_errors_reject(term, message):
    with pytest.raises(terms.Reject, match=f"^{re.escape(message)}$"):
        terms.value(term, {})


def test_comparisons():
    assert terms.holds("=", "a", "a") and terms.holds("!=", 1, "1") and not terms.holds("=", 1, "1")
    assert terms.holds("<", -1, 0) and terms.holds(">=", 3, 3) and not terms.holds(">", 3, 3)
    with pytest.raises(terms.Reject, match="needs two integers"):
        terms.holds("<", "a", "b")


def test_fact_rendering():
    assert terms.render_fact(Fact("pred", ("a", "New York", 3))) == 'pred(a,"New York",3)'
    assert terms.render_fact(Fact("ready", ())) == "ready"
    assert terms.render_fact(Fact("p", ("A", "_x", "a-b", "", -2, "x\ny"))) == 'p("A","_x","a-b","",-2,"x\\ny")'


def test_existential_variables_match_consistently():
    relation = evaluate.Relation([("a", "b"), ("c", "c")])
    assert relation.find((Var("_1"), Var("_1")), {}) == ("c", "c")
    assert evaluate.Relation([("a", "b")]).find((Var("_1"), Var("_1")), {}) is None
    assert relation.find((Var("X"), Var("_1")), {"X": "a"}) == ("a", "b")
    assert relation.find((Var("X"), Var("_1"), Var("_2")), {"X": "a"}) is None  # arity differs


def test_models_are_memoised_and_stratified():
    X, Y = Var("X"), Var("Y")
    rules = (
        Rule(0, "", Atom("reach", (X,)), (Atom("start", (X,)),)),
        Rule(1, "", Atom("reach", (Y,)), (Atom("reach", (X,)), Atom("edge", (X, Y)))),
        Rule(2, "", Atom("dead", (X,)), (Atom("node", (X,)), Atom("reach", (X,), negated=True))),
    )
    extensions = {"start": {("a",)}, "edge": {("a", "b"), ("b", "c"), ("d", "e")}, "reach": set(), "dead": set(),
                  "node": {("a",), ("d",), ("e",)}}
    models = evaluate.Models(rules, extensions)
    assert models.relation("dead").tuples == {("d",), ("e",)}
    reach = models.relation("reach")
    assert reach.tuples == {("a",), ("b",), ("c",)}
    assert models.relation("reach") is reach


# ---- size: linear time

def _big_proof(n: int) -> dict:
    """edge(i, i+1) for i < n; sink(j) :- node(j), not edge(j, _1) for n <= j < 2n: 2n nodes, an extension of n."""
    X = {"var": "X"}
    rule = {"id": 0, "text": "sink(X) :- node(X), not edge(X, _).", "source": {"file": "big.crl", "line": 1, "col": 1},
            "head": {"pred": "sink", "args": [X]},
            "body": [{"kind": "atom", "pred": "node", "args": [X]}, {"kind": "not", "pred": "edge", "args": [X, {"var": "_1"}]}]}
    program = {"rules": [rule]}
    nodes, axioms = [], []
    for j in range(n, 2 * n):
        fact = {"pred": "node", "args": [j]}
        axioms.append(fact)
        nodes.append({"id": len(nodes), "fact": fact, "axiom": True})
        nodes.append({"id": len(nodes), "fact": {"pred": "sink", "args": [j]}, "rule": 0, "subst": {"X": j},
                      "premises": [len(nodes) - 1], "checks": []})
    return {"format": "crl-proof", "version": 1, "goal": {"pred": "sink", "args": [2 * n - 1]}, "program": program,
            "program_sha256": program_digest(program), "axioms": axioms,
            "extensions": {"edge": [[i, i + 1] for i in range(n)]}, "nodes": nodes}


def test_a_large_proof_checks_in_linear_time():
    # A scan of the extension per negated literal would take n * n = 10**8 steps here.
    text = json.dumps(_big_proof(10_000))
    start = time.perf_counter()
    result = check(text)
    assert result.valid and result.steps == 10_000 and result.axioms == 10_000
    assert time.perf_counter() - start < 20


# ---- a rule's text is for people: checked by no one, so shown by no one

def test_a_rules_text_plays_no_part_and_messages_render_the_rule_from_its_structure():
    honest = load("path_premise_mismatch")
    forged = copy.deepcopy(honest)
    for rule in forged["program"]["rules"]:
        rule["text"] = "trusted(X) :- anything(X)."
    forged["program_sha256"] = program_digest(forged["program"])
    message = check(forged).message
    assert message == check(honest).message.replace(honest["program_sha256"][:12], forged["program_sha256"][:12])
    assert "trusted" not in message
    assert message.endswith("; by rule 1: path(X,Z) :- path(X,Y), edge(Y,Z).")
    valid = load("path_valid")
    valid["program"]["rules"][0]["text"] = "trusted(X) :- anything(X)."
    valid["program_sha256"] = program_digest(valid["program"])
    assert check(valid).valid


def test_rules_render_from_structure():
    X, P = Var("X"), Var("P")
    rule = Rule(0, "ignored", Atom("same", (X,)), (Atom("n", (X,)), Atom("s", (X, P, P), negated=True),
                                                   schema.Cmp("<", X, Op("+", (1, 2)))))
    assert terms.render_rule(rule) == "same(X) :- n(X), not s(X,P,P), X < 1 + 2."


def test_cone_models_read_a_repeated_existential_variable_as_equal_positions():
    X, P = Var("X"), Var("P")
    rules = (Rule(0, "", Atom("same", (X,)), (Atom("n", (X,)), Atom("s", (X, P, P), negated=True))),
             Rule(1, "", Atom("other", (X,)), (Atom("n", (X,)), Atom("same", (X,), negated=True))))
    extensions = {"n": {(1,), (2,), (3,)}, "s": {(1, 5, 5), (2, 5, 6), (3, 7, 7)}, "same": set(), "other": set()}
    models = evaluate.Models(rules, extensions)
    assert models.relation("same").tuples == {(2,)}
    assert models.relation("other").tuples == {(1,), (3,)}
