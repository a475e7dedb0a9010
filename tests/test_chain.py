"""Goal chaining: plans through subgoals, the chain behind a plan, lemmas reused across goals."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

import crl
from crl import cli
from crl.planning.chain import explain, plan_via
from crl.proof import prove_chain, summarize

sys.path.insert(0, str(Path(__file__).parent))
import bfs_reference  # noqa: E402
import gridgen  # noqa: E402

WORLDS = Path(__file__).resolve().parents[1] / "worlds"


def key_as_goal(map_text: str, letter: str) -> str:
    """The map with goal cells made floor and the cells of key `letter` made goals."""
    return map_text.replace("G", ".").replace(letter, "G")


@pytest.mark.parametrize("chunk", range(4))
def test_first_segment_is_an_optimal_plan_to_its_subgoal(chunk):
    tried = 0
    for seed in range(chunk * 40, chunk * 40 + 40):
        map_text = gridgen.small_map(seed)
        letters = sorted({c for c in map_text if c.islower()})
        if not letters:
            continue
        letter = letters[0]
        program = crl.parse(gridgen.to_crl(map_text))
        via = plan_via(program, f"has_key({letter})")
        to_key = bfs_reference.solve(key_as_goal(map_text, letter))
        whole = bfs_reference.solve(map_text)
        if not to_key.solvable:
            assert not via.plan.solvable
            continue
        if not via.plan.solvable:
            # The key is reachable but no goal is reachable from where it is picked up.
            assert not whole.solvable or "goal" in via.plan.explanation
            continue
        tried += 1
        first, *rest = via.segments
        assert first.length == to_key.length, (seed, map_text)
        assert sum(s.length for s in via.segments) == via.plan.length
        assert via.plan.length >= whole.length and via.optimum == whole.length
        assert via.plan.replay.invalid == [] and via.plan.replay.reached_goal
        assert crl.check(via.plan.proof.to_json()).valid, seed
    assert tried >= 5


def test_via_plan_on_the_paper_world_costs_nothing_when_the_subgoals_are_on_the_way(capsys):
    assert cli.main(["plan", str(WORLDS / "paper.crl"), "--via", "has_key(a); has_key(b)"]) == 0
    out = capsys.readouterr().out
    assert "segment 1: has_key(a): steps 1-4 (4 moves)" in out
    assert "segment 2: has_key(b): steps 5-11 (7 moves)" in out
    assert "total: 17 moves through 2 subgoals, the unconstrained optimum is 17" in out


def test_a_detour_costs_and_says_so(capsys):
    assert cli.main(["plan", str(WORLDS / "paper.crl"), "--via", "at(1, 7)"]) in (0, 1)
    out = capsys.readouterr().out
    assert "unconstrained optimum is 17" in out or "not reachable" in out


def test_bad_subgoals_are_usage_errors(capsys):
    assert cli.main(["plan", str(WORLDS / "paper.crl"), "--via", "has_key(z)"]) == 2
    assert cli.main(["plan", str(WORLDS / "paper.crl"), "--via", "reached(1, 1)"]) == 2
    err = capsys.readouterr().err
    assert "no key z" in err and "has_key(K) or at(X, Y)" in err


def test_explain_names_keys_before_their_doors_with_proof_lines():
    result = crl.plan(crl.load(WORLDS / "paper.crl"))
    links = explain(result)
    assert [link.what for link in links] == ["key a", "door A", "key b", "door B", "goal"]
    steps = [link.step for link in links]
    assert steps == sorted(steps)
    for link in links:
        for i in link.nodes:
            assert result.proof.nodes[i].clause is not None


def test_explain_leaves_out_keys_no_door_needs(capsys):
    assert cli.main(["explain", str(WORLDS / "decoys.crl")]) == 0
    chain = capsys.readouterr().out.splitlines()[0]
    assert chain.startswith("start -> ") and chain.endswith("goal (step 19)")
    assert chain.count("key") == chain.count("door")


def test_explain_a_proof_file_and_a_program(tmp_path, capsys):
    proof = tmp_path / "p.json"
    assert cli.main(["prove", "path(a, d)", str(WORLDS.parent / "examples" / "graph.crl"), "-o", str(proof)]) == 0
    capsys.readouterr()
    assert cli.main(["explain", str(proof)]) == 0
    assert capsys.readouterr().out.startswith("path x3 (path(a,b) .. path(a,d))  <-  axioms edge")


def test_chained_goals_reuse_lemmas_and_check():
    model = crl.evaluate(crl.load(WORLDS.parent / "examples" / "graph.crl"))
    chain = prove_chain(model, ["path(a, c)", "path(a, d)", "hops(d, N)"])
    first, second, third = chain.segments
    assert first.lemmas == () and second.lemmas  # path(a, d) builds on path(a, c)
    assert second.node - second.first + 1 == 2  # one new step and one new axiom
    assert crl.check(chain.proof.to_json()).valid


def test_a_second_proof_in_the_same_model_builds_no_step_twice():
    model = crl.evaluate(crl.load(WORLDS.parent / "examples" / "graph.crl"))
    model.proof("path(a, d)")
    built = dict(model.lemmas)
    model.proof("path(a, c)")
    assert model.lemmas == built  # every step of the second proof was already built


def test_summary_of_a_plan_proof():
    result = crl.plan(crl.load(WORLDS / "paper.crl"))
    text = summarize(result.proof)
    assert text.startswith("plan_goal(10,7,3)  <-  at x18")
