"""`Relation` (crl/engine/relation.py) against a plain reference: a dict of facts in insertion order.

Every change goes through the relation's methods (add_inputs, advance, insert, discard), mixed at
random with indexes built at random moments; after each one, every index must hold exactly the
facts, each bucket in the order the facts were added (evaluation's join order, hence its proofs,
depends on it), a key's one tuple kept bare and several in a bucket, and no empty bucket may be
left behind by a removal. An index, once built, stays the
same dict throughout (compiled rules keep it from one run to the next).
"""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from crl.engine.relation import Relation
from crl.program.inputs import Rows

ARITY = 3
rows = st.tuples(*[st.integers(0, 3)] * ARITY)
positions = st.sampled_from([(0,), (1,), (2,), (0, 1), (1, 2), (0, 2), (0, 1, 2)])
provenances = st.one_of(st.none(), st.tuples(st.integers(0, 5)))
operations = st.one_of(
    st.tuples(st.just("inputs"), st.lists(rows, max_size=4)),
    st.tuples(st.just("derive"), st.dictionaries(rows, provenances, max_size=4)),
    st.tuples(st.just("insert"), rows, provenances),
    st.tuples(st.just("discard"), rows),
    st.tuples(st.just("index"), positions),
    st.tuples(st.just("bulk"), st.lists(rows, max_size=4)),
)


def expected_index(facts: dict, where: tuple[int, ...]) -> dict:
    out: dict = {}
    for row in facts:
        key = row[where[0]] if len(where) == 1 else tuple(row[p] for p in where)
        out.setdefault(key, []).append(row)
    return out


@given(st.lists(rows, max_size=6), st.lists(operations, max_size=40))
def test_every_change_keeps_every_index_exact_and_in_insertion_order(shared, ops):
    rel = Relation("r", ARITY)
    # A fact file's frozen rows, handed over uncopied: the relation reads them as a dict to None and
    # takes a dict of its own before any write, leaving the rows as they were.
    given_rows = Rows(shared)
    rel.add_inputs(given_rows, share=True)
    assert rel.facts is given_rows or not shared
    if shared:  # sharing is for a relation no rule derives (make_relations): evaluation never writes it
        ops = [op for op in ops if op[0] not in ("derive", "bulk")]
    facts: dict = dict.fromkeys(rel.facts)  # the reference: row -> provenance, in the order rows were added
    built: dict = {}  # each index as first built
    for op in ops:
        kind = op[0]
        if kind == "inputs":
            rel.add_inputs(op[1])
            for row in op[1]:
                facts.setdefault(row, None)
        elif kind == "derive":  # what compiled rules do: write candidates absent from facts into new
            fresh = {row: prov for row, prov in op[1].items() if row not in facts}
            rel.new.update(fresh)
            assert rel.advance() == bool(fresh)
            assert rel.delta == fresh
            facts.update(fresh)
        elif kind == "insert":
            rel.insert(op[1], op[2])
            facts[op[1]] = op[2]
        elif kind == "discard":
            rel.discard(op[1])
            facts.pop(op[1], None)
        elif kind == "bulk":  # DuckDB's bulk load (crl/engine/duck.py): facts written at once, then the indexes
            rel.facts.update(dict.fromkeys([row for row in op[1] if row not in rel.facts], 0))
            rel.rebuild_indexes()
            for row in op[1]:
                facts.setdefault(row, 0)
        else:
            built.setdefault(op[1], rel.index(op[1]))
        assert list(rel.facts.items()) == list(facts.items())
        assert all(rel.indexes[where] is idx for where, idx in built.items())
        assert given_rows == set(shared)
        for where, idx in rel.indexes.items():
            assert {key: list(Relation.rows_at(bucket)) for key, bucket in idx.items()} == expected_index(facts, where), where
            # An index that keeps singles bare holds a key's one tuple itself and several in a bucket;
            # any other holds every key's tuples in a bucket (compiled rules read each form by its flag).
            bare = rel.keeps_bare(where)
            assert all((type(bucket) is dict) == (not bare or len(expected_index(facts, where)[key]) > 1)
                       for key, bucket in idx.items()), where


def test_an_index_keeps_singles_bare_when_at_least_half_its_keys_hold_one_tuple():
    cells = Relation("cell", 2)
    cells.add_inputs([(1, "a"), (2, "a"), (3, "a"), (3, "b")])
    assert cells.index((0,)) == {1: (1, "a"), 2: (2, "a"), 3: {(3, "a"): None, (3, "b"): None}}
    assert cells.keeps_bare((0,))
    edges = Relation("edge", 2)
    edges.add_inputs([(1, "a"), (1, "b"), (2, "a"), (2, "b"), (3, "a")])
    assert edges.index((0,)) == {1: {(1, "a"): None, (1, "b"): None}, 2: {(2, "a"): None, (2, "b"): None},
                                 3: {(3, "a"): None}}
    assert not edges.keeps_bare((0,))
    empty = Relation("later", 2)  # built before any tuple: the form that costs nothing to read
    assert empty.index((0,)) == {} and not empty.keeps_bare((0,))
    empty.add_inputs([(1, "a")])
    assert empty.index((0,)) == {1: {(1, "a"): None}}


def test_a_removal_leaves_the_other_rows_of_its_bucket_in_order():
    rel = Relation("r", 2)
    rel.add_inputs([(1, "a"), (1, "b"), (1, "c"), (2, "a")])
    by_first = rel.index((0,))
    rel.discard((1, "b"))
    rel.discard((2, "a"))
    rel.insert((1, "b"), (0, (1, "a")))
    assert [list(Relation.rows_at(by_first[k])) for k in by_first] == [[(1, "a"), (1, "c"), (1, "b")]]
    rel.discard((1, "a"))
    rel.discard((1, "c"))
    assert by_first == {1: (1, "b")}  # one tuple left: kept bare again
    assert rel.facts[(1, "b")] == (0, (1, "a"))
