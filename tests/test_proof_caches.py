"""The proof layer's caches (crl/proof/extract.py, encode.py): owned there, passed explicitly, dropped with what they describe."""

from __future__ import annotations

import gc
import importlib
import json

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import crl
import strategies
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


def _node_values(proof) -> list[tuple]:
    return [(node.pred, node.args, node.clause, node.premises, node.subst, node.checks) for node in proof.nodes]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.programs())
def test_a_proof_without_lemmas_rebuilds_the_same_steps_when_read(pair):
    """Without lemmas a node's substitution and checks are rebuilt when first read; with them they are
    built as the step is. Both must be the same steps, and the first read must be the one kept."""
    _data, text = pair
    model = evaluate(crl.parse(text, "generated.crl"))
    lemmas: dict = {}
    for pred in sorted(model.program.derived()):
        for args in sorted(model.facts(pred), key=str)[:4]:
            lazy = extract_module.extract(model, pred, args)
            eager = extract_module.extract(model, pred, args, lemmas)
            first = [(node.subst, node.checks) for node in lazy.nodes]
            assert _node_values(lazy) == _node_values(eager), text
            assert all(node.subst is s and node.checks is c for node, (s, c) in zip(lazy.nodes, first))
            assert encode.proof_json(lazy) == encode.proof_json(eager)


_JSON = st.recursive(st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(),
                     lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=4),
                     max_leaves=20)


@settings(max_examples=60, deadline=None)
@given(_JSON)
def test_the_proof_file_encoder_writes_what_json_writes(value):
    plain = json.JSONEncoder(ensure_ascii=False, check_circular=False).encode
    assert encode._compact_encoder()(value) == plain(value)
