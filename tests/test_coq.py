"""The Coq export: coqc accepts the exports of valid proofs and rejects those of tampered ones.

coqc is Debian's `coq` package; without it these tests skip (`.ci/run` installs it).
"""

from __future__ import annotations

import copy
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings

import crl
from crl.export import ExportError, export_coq
from crl.proof import extract

sys.path.insert(0, str(Path(__file__).parent))
import strategies  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("coqc") is None,
                                reason="coqc not found; install it with: apt-get update && apt-get install -y coq")

EXAMPLE = r"""
edge(a, b). edge(b, c). edge(c, d). edge(b, "New \"York\" *) (* é"). node(a). node(e). w(a, 3). w(b, -4).
path(X, Y) :- edge(X, Y).
path(X, Z) :- path(X, Y), edge(Y, Z).
sink(X) :- node(X), not edge(X, _).
far(X) :- node(X), X != a, not path(a, X).
score(X, S) :- w(X, A), path(X, Y), w2(Y, B), S = A * 10 + B / 3 - (A mod 2), S != 0.
w2(Y, B) :- w(Y, B).
w2(c, 7).
small(X) :- w(_, X), X < 0.
shifted(Z) :- w(_, A), Z = (A bshl 3) bxor (A band 5).
next(X + 1) :- w(_, X).
"""


def coqc(text: str, folder: Path, name: str = "Proof") -> subprocess.CompletedProcess:
    path = folder / f"{name}.v"
    path.write_text(text, encoding="utf-8")
    return subprocess.run(["coqc", "-noglob", path.name], capture_output=True, text=True, cwd=folder, timeout=300)


def proof_of(source: str, goal: str) -> dict:
    return crl.evaluate(crl.parse(source, "example.crl")).proof(goal).to_json()


@pytest.mark.parametrize("goal, assumptions", [
    ("path(a, d)", None), ("sink(e)", None), ('path(a, "New \\"York\\" *) (* é")', None), ("score(b, -38)", None),
    ("small(-4)", None), ("shifted(-28)", None), ("next(-3)", None), ("w2(c, 7)", None), ("far(e)", "naf_"),
])
def test_coqc_accepts_exported_proofs_and_lists_only_negation_over_derived_facts(goal, assumptions, tmp_path):
    result = coqc(export_coq(proof_of(EXAMPLE, goal)), tmp_path)
    assert result.returncode == 0, result.stderr
    if assumptions is None:
        assert "Closed under the global context" in result.stdout
    else:  # far/1 negates path, a derived predicate: the one thing assumed, by name
        assert result.stdout.startswith("Axioms:\nnaf_") and "~ P" in result.stdout, result.stdout


def _tamper(data: dict, node: int, **fields) -> dict:
    """A copy with node `node` changed; a changed last node changes the goal too, as a forger would."""
    data = copy.deepcopy(data)
    data["nodes"][node].update(fields)
    if node == len(data["nodes"]) - 1:
        data["goal"] = data["nodes"][node]["fact"]
    return data


def test_coqc_rejects_tampered_proofs(tmp_path):
    path = proof_of(EXAMPLE, "path(a, d)")
    assert path["nodes"][3]["subst"] == {"X": "a", "Y": "b", "Z": "c"}
    small = proof_of(EXAMPLE, "small(-4)")
    step = next(i for i, node in enumerate(small["nodes"]) if "rule" in node)
    sink = proof_of(EXAMPLE, "sink(e)")
    cases = {
        "a wrong substitution": _tamper(path, 3, subst={"X": "a", "Y": "c", "Z": "c"}),
        "a missing premise": _tamper(path, 3, premises=[1]),
        "an extra premise": _tamper(path, 3, premises=[1, 2, 0]),
        # (A premise that is another *input* fact is accepted when the needed fact is input too: Coq proves
        # membership by computation, so any proof of a true membership will do.)
        "a premise proving another fact": _tamper(path, 3, premises=[0, 2]),
        # small(3) :- w(a, 3), 3 < 0: every fact right, the comparison false.
        "a false comparison": _tamper(_tamper(small, step - 1, fact={"pred": "w", "args": ["a", 3]}), step,
                                      fact={"pred": "small", "args": [3]}, subst={"X": 3, "_1": "a"},
                                      checks=[{"op": "<", "left": 3, "right": 0}]),
        "an axiom that is no input fact": _tamper(path, 0, fact={"pred": "edge", "args": ["a", "c"]}),
        "a negation over an input fact that fails": _tamper(
            _tamper(sink, 0, fact={"pred": "node", "args": ["a"]}), 1, fact={"pred": "sink", "args": ["a"]},
            subst={"X": "a"}),
    }
    for name, data in cases.items():
        assert not crl.check(data).valid, name  # the tampered proof is wrong for crl's checker too
        result = coqc(export_coq(data), tmp_path, "Tampered")
        assert result.returncode != 0, f"coqc accepted {name}"
        assert "Error" in result.stderr, (name, result.stderr)


def test_a_negation_over_input_without_its_extension_is_not_exported():
    data = proof_of(EXAMPLE, "sink(e)")
    data["extensions"] = {}  # without the complete edge facts, `not edge(e, _)` would be checked against the axioms
    assert not crl.check(data).valid
    with pytest.raises(ExportError, match="negates edge, and the proof lacks its extension"):
        export_coq(data)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.programs())
def test_coqc_accepts_the_proofs_of_generated_programs(tmp_path_factory, pair):
    _, text = pair
    model = crl.evaluate(crl.parse(text, "generated.crl"))
    folder = tmp_path_factory.mktemp("coq")
    for i, pred in enumerate(sorted(model.program.derived())[:3]):
        for args in sorted(model.facts(pred), key=repr)[:1]:
            proof = extract(model, pred, args).to_json()
            assert crl.check(proof).valid
            try:
                exported = export_coq(json.dumps(proof))
            except ExportError as err:  # a negated pattern that repeats an existential variable
                assert "repeats an existential variable" in str(err)
                continue
            result = coqc(exported, folder, f"G{i}")
            assert result.returncode == 0, (text, pred, args, result.stderr[-2000:])


def test_the_paper_plan_is_accepted_by_coqc_without_axioms(tmp_path):
    plan = crl.plan(crl.load(Path(__file__).resolve().parents[1] / "worlds" / "paper.crl"))
    result = coqc(export_coq(plan.proof.to_json()), tmp_path)
    assert result.returncode == 0 and "Closed under the global context" in result.stdout, result.stderr


def test_prove_and_plan_write_coq_files_that_coqc_accepts(tmp_path, capsys):
    from crl import cli

    root = Path(__file__).resolve().parents[1]
    assert cli.main(["prove", "path(a, d)", str(root / "examples" / "graph.crl"), "--coq", str(tmp_path / "Path.v")]) == 0
    assert cli.main(["plan", str(root / "worlds" / "paper.crl"), "--coq", str(tmp_path / "Paper.v")]) == 0
    capsys.readouterr()
    for name in ("Path", "Paper"):
        done = subprocess.run(["coqc", "-noglob", f"{name}.v"], capture_output=True, text=True, cwd=tmp_path,
                              timeout=300)
        assert done.returncode == 0 and "Closed under the global context" in done.stdout, done.stdout + done.stderr
    assert cli.main(["prove", "path(a, X)", str(root / "examples" / "graph.crl"), "--all", "--coq",
                     str(tmp_path / "All.v")]) == 2
