"""Evaluation that records every derived fact's premises in full (`Model.records_premises`, the planner's
search): the same model as the naive reference, each fact's provenance a derivation from facts of the
model, and its proof of the height of the stage the fact first appears in, checked by the checker."""

from __future__ import annotations

import sys
from pathlib import Path

from hypothesis import HealthCheck, given, reject, settings

import crl
from crl.engine import Model, evaluate
from crl.proof import extract

sys.path.insert(0, str(Path(__file__).parent))
import reference  # noqa: E402
import strategies  # noqa: E402


class Recording(Model):
    records_premises = True


def _premises_are_facts(model) -> None:
    rules = {clause.id: clause for clause in model.program.rules}
    for pred in model.program.derived():
        for args in model.facts(pred):
            prov = model.relation(pred).facts[args]
            if prov is None:  # also an input fact
                continue
            assert type(prov) is tuple, (pred, args, prov)  # no compact mark: the premises themselves
            atoms = rules[prov[0]].positives
            assert rules[prov[0]].head.pred == pred and len(prov) == 1 + len(atoms)
            for atom, premise in zip(atoms, prov[1:]):
                assert model.contains(atom.pred, premise)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.programs())
def test_the_recorded_model_is_the_reference_model_with_its_premises(pair):
    data, text = pair
    program = crl.parse(text, "generated.crl")
    try:
        expected = reference.evaluate(data, max_steps=300_000)
    except reference.TooLarge:
        reject()
    model = evaluate(program, model_type=Recording)
    got = model.relations()
    for pred in set(got) | set(expected):
        assert got.get(pred, set()) == expected.get(pred, set()), (text, pred)
    _premises_are_facts(model)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.positive_programs())
def test_recorded_proofs_have_the_height_of_the_first_stage_and_check(pair):
    data, text = pair
    model = evaluate(crl.parse(text, "generated.crl"), model_type=Recording)
    compact = evaluate(crl.parse(text, "generated.crl"))
    for (pred, args), stage in reference.stages(data).items():
        if stage == 0 and model.provenance(pred, args) is None:
            continue
        proof = extract(model, pred, args)
        assert proof.height == stage == extract(compact, pred, args).height, (text, pred, args)
        assert crl.check(proof.to_json()).valid, (text, pred, args)


def test_the_planner_records_premises_and_its_proof_is_the_compact_ones():
    world = crl.load(Path(__file__).resolve().parents[1] / "worlds" / "maze.crl")
    plan = crl.plan(world)
    assert plan.solvable and type(plan.proof.model).records_premises
    compact = evaluate(world, goals=["plan_goal"], stop_when="plan_goal")
    again = extract(compact, "plan_goal", plan.proof.goal.args)
    assert [(node.pred, node.args, node.premises) for node in again.nodes] == \
        [(node.pred, node.args, node.premises) for node in plan.proof.nodes]
    assert crl.check(plan.proof.to_json()).valid
