"""The proof layer's caches (crl/proof/extract.py, encode.py): owned there, passed explicitly, dropped with what they describe."""

from __future__ import annotations

import gc
import importlib

import crl
from crl.engine import evaluate
from crl.proof import encode

extract_module = importlib.import_module("crl.proof.extract")  # `crl.proof.extract` is also the function

GRAPH = "e(1,2). e(2,3). e(3,4). p(X,Y) :- e(X,Y). p(X,Z) :- p(X,Y), e(Y,Z)."


def test_lemmas_are_the_callers_and_reused_only_for_an_unchanged_derivation():
    model = evaluate(crl.parse(GRAPH))
    assert not hasattr(model, "lemmas")  # the engine's model carries no proof-layer state
    lemmas: dict = {}
    first = extract_module.extract(model, "p", (1, 4), lemmas)
    assert set(lemmas) == {(node.pred, node.args) for node in first.nodes}
    built = {key: step for key, step in lemmas.items()}
    again = extract_module.extract(model, "p", (1, 3), lemmas)
    assert all(lemmas[key] is built[key] for key in built)  # nothing rebuilt
    assert [n.fact for n in again.nodes] == [n.fact for n in extract_module.extract(model, "p", (1, 3)).nodes]
    # A lemma whose fact now has another derivation is built again, not reused.
    stale = (("forged",),) + built[("p", (1, 3))][1:]
    lemmas[("p", (1, 3))] = stale
    extract_module.extract(model, "p", (1, 4), lemmas)
    assert lemmas[("p", (1, 3))] is not stale and lemmas[("p", (1, 3))][0] == model.provenance("p", (1, 3))


def test_a_clause_shape_is_kept_while_its_clause_lives():
    program = crl.parse("q(X, Z) :- r(X, Y), r(Y, Z), Z = X + 1.")
    clause = program.rules[0]
    shape = extract_module._shape(clause)
    assert extract_module._shape(clause) is shape and not hasattr(clause, "_shape")
    key = id(clause)
    del program, clause
    gc.collect()
    assert key not in extract_module._SHAPES


def test_the_encoded_program_is_cached_beside_the_program_not_on_it():
    program = crl.parse(GRAPH)
    data = encode.program_json(program)
    assert encode.program_json(program) is data and encode.program_digest(program) == encode.digest(data)
    assert not [name for name in vars(program) if "program" in name]
    copied = program.with_facts({"e": ({(4, 5)}, set())})
    assert encode.program_json(copied) == data and encode.program_digest(copied) == encode.program_digest(program)
