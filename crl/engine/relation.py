"""One relation's tuples through the semi-naive life cycle, with its hash indexes.

Owns: `Relation`. Does not own: what is derived (compiled rules write into `new`).

Life cycle (as in datafrog's Variable): compiled rules put candidate tuples into `new`, each
mapped to its provenance; `advance()` moves `new` into `facts` and makes it the `delta`, so a
tuple is `new` -> `delta` -> stable in `facts`. Input relations simply never get `new` tuples.

Invariants:
- `delta` is a subset of `facts` (the tuples first derived in the last iteration), and
  `new` is disjoint from `facts` (rules test `t not in facts` before writing).
- `facts[t]` is the provenance of `t`: None for an input fact, else `(rule id, premise, ...)`,
  the premises being the tuples matched by the rule's positive body atoms in body order.
  The first derivation of a tuple is kept: later ones never overwrite it.
- every index holds exactly `facts`, keyed by the values at its positions (a bare value for
  one position, a tuple for several).
"""

from __future__ import annotations

from operator import itemgetter


_ABSENT = object()


class Relation:
    __slots__ = ("name", "arity", "facts", "delta", "new", "indexes", "_keys")

    def __init__(self, name: str, arity: int):
        self.name = name
        self.arity = arity
        self.facts: dict[tuple, tuple | None] = {}
        self.delta: dict[tuple, tuple | None] = {}
        self.new: dict[tuple, tuple | None] = {}
        self.indexes: dict[tuple[int, ...], dict] = {}
        self._keys: dict[tuple[int, ...], itemgetter] = {}

    def __len__(self) -> int:
        return len(self.facts)

    def __repr__(self) -> str:
        return f"Relation({self.name}/{self.arity}: {len(self.facts)} facts)"

    def add_inputs(self, rows) -> None:
        """Add input facts (provenance None); indexes built later see them, existing ones get them now."""
        if not self.indexes:
            if self.facts:
                self.facts.update(dict.fromkeys(rows))
            else:  # one dict, not a second one copied into the first: on millions of facts that is the peak
                self.facts = dict.fromkeys(rows)
            return
        for row in rows:
            if row not in self.facts:
                self.facts[row] = None
                self._index_one(row)

    def index(self, positions: tuple[int, ...]) -> dict:
        """The hash index on `positions`, built from the current facts the first time it is asked for."""
        idx = self.indexes.get(positions)
        if idx is None:
            idx = {}
            key = itemgetter(*positions)
            self.indexes[positions] = idx
            self._keys[positions] = key
            for row in self.facts:
                k = key(row)
                bucket = idx.get(k)
                if bucket is None:
                    idx[k] = [row]
                else:
                    bucket.append(row)
        return idx

    def insert(self, row: tuple, provenance) -> None:
        """Add one tuple (or replace its provenance), keeping every index; for incremental maintenance."""
        if row not in self.facts:
            self._index_one(row)
        self.facts[row] = provenance

    def discard(self, row: tuple) -> None:
        """Remove one tuple and its index entries, if present; for incremental maintenance."""
        if self.facts.pop(row, _ABSENT) is _ABSENT:
            return
        for positions, idx in self.indexes.items():
            k = self._keys[positions](row)
            bucket = idx[k]
            bucket.remove(row)
            if not bucket:
                del idx[k]

    def _index_one(self, row: tuple) -> None:
        for positions, idx in self.indexes.items():
            k = self._keys[positions](row)
            bucket = idx.get(k)
            if bucket is None:
                idx[k] = [row]
            else:
                bucket.append(row)

    def advance(self) -> bool:
        """Make the tuples derived in this iteration the delta; report whether there were any."""
        new = self.new
        if not new:
            if self.delta:
                self.delta = {}
            return False
        self.facts.update(new)
        for positions, idx in self.indexes.items():
            key = self._keys[positions]
            get = idx.get
            for row in new:
                k = key(row)
                bucket = get(k)
                if bucket is None:
                    idx[k] = [row]
                else:
                    bucket.append(row)
        self.delta = new
        self.new = {}
        return True
