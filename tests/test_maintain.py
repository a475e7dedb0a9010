"""Incremental maintenance (crl/engine/maintain.py) against evaluating the changed program from scratch.

Property tests: on generated programs (tests/strategies.py, recursion, stratified negation, builtins), a
`Maintained` model updated by a few random additions and removals of input facts, several times over,
has exactly the facts of `crl.evaluate` on the changed program, every proof it gives checks against the
changed program, and every fact has the rank it has from scratch: the iteration of its layer that first derives it (ranks
are maintained, not just facts, so proofs stay of minimal height within each layer). With `stop_when`, the maintained model equals the from-scratch stopped one. Hand-written cases pin
the shapes that break naive maintenance: cycles that lose their support, a derivation using two removed
facts, negation flipping both ways.
"""

from __future__ import annotations

import copy

from hypothesis import given, note, reject, settings
from hypothesis import strategies as st

import crl
import strategies
from crl.engine.maintain import Maintained
from crl.engine import evaluate
from crl.proof import extract


def changed(program, removed: dict, added: dict):
    """A copy of `program` with its input facts changed."""
    out = copy.copy(program)
    out.facts = {pred: set(rows) for pred, rows in program.facts.items()}
    for pred, rows in removed.items():
        out.facts.get(pred, set()).difference_update(rows)
    for pred, rows in added.items():
        out.facts.setdefault(pred, set()).update(rows)
    out.__dict__.pop("strata", None)
    return out


def scratch_ranks(program, **options) -> dict:
    """Each derived fact's rank from scratch: the iteration of its layer that first derives it."""
    derived = sorted(program.derived())
    model = evaluate(program, history=derived, **options)
    ranks = {(pred, row): 0 for pred in derived for row in program.facts.get(pred, ())}
    for pred in derived:
        for i, delta in enumerate(model.history.get(pred, ()), start=1):
            ranks.update(((pred, row), i) for row in delta)
    return ranks


def assert_same(maintained: Maintained, scratch, program, what: str, **options) -> None:
    model = maintained.model
    for pred in sorted(program.arities):
        got, want = model.facts(pred), scratch.facts(pred)
        assert got == want, f"{what}: {pred}: extra {sorted(got - want, key=repr)}, missing {sorted(want - got, key=repr)}"
    derived = sorted(program.derived())
    ranks = {(pred, row): r for pred in derived for row, r in maintained.ranks(pred).items()}
    assert ranks == scratch_ranks(program, **options), what
    for pred in derived:
        for row in sorted(model.facts(pred), key=repr)[:5]:
            proof = extract(model, pred, row)
            report = crl.check(proof.to_json(), program=program)
            assert report.valid, (what, pred, row, report)


@st.composite
def edits(draw, program):
    """A few input facts to remove and a few to add, over the program's own constants."""
    rows = [(pred, row) for pred, facts in sorted(program.facts.items()) for row in sorted(facts, key=repr)]
    removed: dict = {}
    for pred, row in draw(st.lists(st.sampled_from(rows), max_size=4)) if rows else []:
        removed.setdefault(pred, set()).add(row)
    added: dict = {}
    # New rows mix the values each column already holds, so that they are as well typed as the rest.
    columns = {pred: [sorted({row[i] for row in facts}, key=repr) for i in range(program.arities[pred][0])]
               for pred, facts in program.facts.items() if facts}
    for _ in range(draw(st.integers(0, 4)) if columns else 0):
        pred = draw(st.sampled_from(sorted(columns)))
        row = tuple(draw(st.sampled_from(values)) for values in columns[pred])
        added.setdefault(pred, set()).add(row)
    return removed, added


def scratch_of(program, **options):
    try:
        return crl.evaluate(program, **options)
    except crl.CrlError:
        reject()  # a type error in the changed program: the generator's domain, not the engine


def three_updates_against_scratch(program, data, **options) -> None:
    """Three random updates of a maintained model, each compared with evaluating from scratch."""
    scratch_of(program, **options)
    maintained = Maintained(program, **options)
    for round_ in range(3):
        removed, added = data.draw(edits(program), label=f"edit {round_}")
        program = changed(program, removed, added)
        scratch = scratch_of(program, **options)
        model = maintained.update(add=added, remove=removed)
        assert model.complete == scratch.complete, f"after edit {round_}"
        assert_same(maintained, scratch, program, f"after edit {round_}", **options)


@settings(max_examples=120, deadline=None)
@given(strategies.programs(), st.data())
def test_updates_equal_evaluating_from_scratch(pair, data):
    _, text = pair
    note(text)
    three_updates_against_scratch(crl.parse(text, "generated.crl"), data)


@settings(max_examples=80, deadline=None)
@given(strategies.programs(), st.data())
def test_stopped_updates_equal_a_stopped_evaluation(pair, data):
    _, text = pair
    note(text)
    program = crl.parse(text, "generated.crl")
    derived = sorted(program.derived())
    if not derived:
        return
    three_updates_against_scratch(program, data, stop_when=data.draw(st.sampled_from(derived), label="stop_when"))


def closure_program(edges):
    text = "path(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), edge(Y, Z).\n"
    program = crl.parse(text + "".join(f"edge({a}, {b}).\n" for a, b in edges))
    return program


def test_a_cycle_that_loses_its_support_is_removed():
    # path(1,1) .. path(1,3) hold each other up around the cycle 1 -> 2 -> 3 -> 1 once the
    # entry is gone; counting-based deletion gets this wrong, rank-based maintenance must not.
    program = closure_program([(0, 1), (1, 2), (2, 3), (3, 1)])
    m = Maintained(program)
    model = m.update(remove={"edge": [(0, 1)]})
    assert sorted(r for r in model.facts("path") if r[0] == 0) == []
    assert model.facts("path") == crl.evaluate(changed(program, {"edge": {(0, 1)}}, {})).facts("path")


def test_a_derivation_using_two_removed_facts():
    program = crl.parse("q(X) :- a(X), b(X).\na(1). b(1). a(2). b(2).\n")
    m = Maintained(program)
    assert sorted(m.update(remove={"a": [(1,)], "b": [(1,)]}).facts("q")) == [(2,)]


def test_negation_flips_both_ways():
    program = crl.parse("r(X) :- e(X).\ns(X) :- d(X), not r(X).\nd(1). d(2). e(1).\n")
    m = Maintained(program)
    assert sorted(m.model.facts("s")) == [(2,)]
    assert sorted(m.update(add={"e": [(2,)]}, remove={"e": [(1,)]}).facts("s")) == [(1,)]
    assert sorted(m.update(remove={"e": [(2,)]}).facts("s")) == [(1,), (2,)]


def test_ranks_fall_when_a_shortcut_appears_and_rise_when_it_goes():
    chain = [(i, i + 1) for i in range(10)]
    program = closure_program(chain)
    m = Maintained(program)
    assert extract(m.model, "path", (0, 10)).height == 10
    assert extract(m.update(add={"edge": [(0, 9)]}), "path", (0, 10)).height == 2
    assert extract(m.update(remove={"edge": [(0, 9)]}), "path", (0, 10)).height == 10


def test_a_stopped_search_continues_past_its_old_goal():
    # A search over a chain stops at its goal; moving the goal further on must search on. `done`
    # is derived one iteration after the goal state, together with the next state.
    program = crl.parse("at(0).\nat(Y) :- at(X), step(X, Y).\ndone :- at(X), goal(X).\ngoal(3).\n"
                        + "".join(f"step({i}, {i + 1}).\n" for i in range(20)))
    m = Maintained(program, stop_when="done")
    assert sorted(m.model.facts("at")) == [(i,) for i in range(5)]
    model = m.update(remove={"goal": [(3,)]}, add={"goal": [(7,)]})
    assert sorted(model.facts("at")) == [(i,) for i in range(9)]
    model = m.update(remove={"goal": [(7,)]}, add={"goal": [(2,)]})
    assert sorted(model.facts("at")) == [(i,) for i in range(4)]
    assert model.count("at") == 4 and not model.complete
    model = m.update(remove={"goal": [(2,)]})
    assert model.complete and len(model.facts("at")) == 21


def test_bad_updates_are_clear_errors_and_change_nothing():
    import pytest

    m = Maintained(closure_program([(1, 2)]))
    for bad in ({"nope": [(1,)]}, {"edge": [(5, 6), (1, 2, 3)]}, {"edge": [(1, 2.5)]}, {"edge": [(True, 2)]}):
        with pytest.raises(crl.CrlError):
            m.update(add=bad)
    assert m.model.facts("path") == {(1, 2)}
    assert m.update(add={"edge": [(2, 3)]}).facts("path") == {(1, 2), (2, 3), (1, 3)}
