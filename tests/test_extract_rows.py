"""A proof extracted as rows (crl/proof/extract.py `_rows`, what `extract` walks without lemmas) against the
general walk (`extract_into`), and a plan read off those rows against the plan read off the general walk's nodes."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

from hypothesis import HealthCheck, given, settings

import crl
import strategies
from crl.engine import evaluate
from crl.grid import Simulator
from crl.proof import encode

sys.path.insert(0, str(Path(__file__).parent))
import gridgen  # noqa: E402

extract_module = importlib.import_module("crl.proof.extract")  # `crl.proof.extract` is also the function
plan_module = importlib.import_module("crl.planning.plan")     # `crl.planning.plan` is also the function
LAVA_RULES = 'legend "~" lava.\nblocked(X, Y) :- lava(X, Y).\n'


def _general(model, pred: str, args: tuple):
    nodes: list = []
    extract_module.extract_into(model, pred, args, {}, nodes)
    return extract_module.Proof(model, nodes)


def _values(proof) -> list[tuple]:
    return [(node.pred, node.args, node.clause, node.premises, node.subst, node.checks) for node in proof.nodes]


def _same_proof(rows, general) -> None:
    assert rows._nodes is None, "extract without lemmas walks rows"
    # What reading a proof's shape needs, before any node is made.
    assert len(rows) == len(general) and rows.steps == general.steps and rows.axioms == general.axioms
    assert rows.heights() == general.heights()
    goals = rows.goal, general.goal
    assert len({(goal.pred, goal.args, goal.premises) for goal in goals}) == 1
    assert [row[:4] for row in rows.rows] == general.rows
    assert rows._nodes is None
    assert _values(rows) == _values(general)
    assert encode.proof_json(rows) == encode.proof_json(general)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(strategies.programs())
def test_rows_are_the_general_walks_nodes_on_generated_programs(pair):
    _data, text = pair
    model = evaluate(crl.parse(text, "generated.crl"))
    for pred in sorted(model.program.derived() | set(model.program.facts)):
        for args in sorted(model.facts(pred), key=str)[:4]:
            _same_proof(extract_module.extract(model, pred, args), _general(model, pred, args))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(gridgen.maps(lava=True))
def test_a_plan_read_off_rows_is_the_plan_read_off_the_general_walk(map_text):
    text = gridgen.to_crl(map_text) + (LAVA_RULES if "~" in map_text else "")
    program = crl.parse(text, "world.crl")
    model = evaluate(program, goals=["plan_goal"], stop_when="plan_goal", model_type=plan_module.SearchModel)
    world = plan_module.with_rules(plan_module.world_of(program), model)
    for goal in sorted(model.facts("plan_goal")):
        rows, general = extract_module.extract(model, "plan_goal", goal), _general(model, "plan_goal", goal)
        fast, slow = plan_module.read_plan(world, rows), plan_module.read_plan(world, general)
        assert rows._nodes is None, "reading the plan needs no node"
        for result in (fast, slow):
            result.replay = Simulator(world).replay(result.moves)
        assert (fast.moves, fast.path, fast.keys, fast.steps) == (slow.moves, slow.path, slow.keys, slow.steps)
        assert [str(step) for step in fast.steps] == [str(step) for step in slow.steps]
        assert plan_module.describe(fast) == plan_module.describe(slow)
        text = plan_module.describe(fast, show_map=False).split("\n")
        assert text[2:2 + len(fast.steps)] == [str(step) for step in fast.steps]
        _same_proof(rows, general)
        assert plan_module.to_json(fast) == plan_module.to_json(slow)
        assert crl.check(rows.to_json()).valid


def test_a_step_reads_as_before():
    step = plan_module.Step(4, "down", (3, 3), "picks up key a", 17, "r", ("a",))
    assert str(step) == "4. down to (3,3): picks up key a"
    assert (step.number, step.move, step.to, step.node, step.rule, step.picked) == (4, "down", (3, 3), 17, "r", ("a",))
    assert plan_module.Step(1, "up", (0, 0), "floor", 0, "r").picked == ()
