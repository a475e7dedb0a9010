"""One relation's tuples through the semi-naive life cycle, with its hash indexes.

Owns: `Relation`, and every change of its `facts` and indexes: `add_inputs`, `advance`
(evaluation), `insert` and `discard` (incremental maintenance). Does not own: what is derived
(compiled rules, crl/engine/compile.py, write candidates into `new` and only read the rest).

Life cycle (as in datafrog's Variable): compiled rules put candidate tuples into `new`, each
mapped to its provenance; `advance()` moves `new` into `facts` and makes it the `delta`, so a
tuple is `new` -> `delta` -> stable in `facts`. Input relations simply never get `new` tuples.

Invariants, always:
- `facts[t]` is the provenance of `t`: None for an input fact (`facts` is a dict, or, for a relation
  no rule derives, the frozen `Rows` its fact file gave, shared with the program and never written), else `(rule id, premise, ...)`,
  the premises being the tuples matched by the rule's positive body atoms in body order, or,
  when evaluation recorded it compactly, a `Derived` (rule id and rank, premises found later).
- every index holds exactly `facts`, keyed by the values at its positions (a bare value for
  one position, a tuple for several), each key mapped to a bucket: a dict used as an ordered
  set, so a tuple leaves it in O(1) and its tuples are iterated in the order they were indexed.
  An index that *keeps singles bare* (`keeps_bare`) maps a key of one tuple to the tuple itself
  instead, and only keys of several to a bucket (`rows_at` reads both forms). Which form an
  index takes is decided once, when it is built: bare when at least half its keys hold one tuple
  (a map's cells, a search's states), where a compiled rule then runs the rest of its body once
  on the tuple instead of entering a loop for it (compile.py); buckets otherwise (a graph's
  edges), where telling the two apart would cost more than it saves.
- an index, once built, stays the same dict for the relation's life (it is only ever changed in
  place), so compiled rules may keep it from one run to the next (crl/engine/compile.py).

Under evaluation (crl/engine/evaluate.py), which only calls `add_inputs` and `advance`:
- `delta` is a subset of `facts` (the tuples first derived in the last iteration), and
  `new` is disjoint from `facts` (rules test `t not in facts` before writing).
- the first derivation of a tuple is kept: a later one never overwrites it, which is what
  makes it a derivation of minimal height within its layer.

Under incremental maintenance (crl/engine/maintain.py), which calls `insert` and `discard`:
- tuples leave `facts`, and a kept tuple's provenance is replaced whenever its recorded
  derivation is lost or beaten: it stays a derivation of least rank (maintain.py), not the
  first one found; `delta` and `new` are left as evaluation left them and never read.
"""

from __future__ import annotations

from operator import itemgetter

from crl.program.inputs import Rows


_ABSENT = object()


class Derived:
    """The provenance of derived tuples, recorded compactly: the rule and the rank (the iteration of
    its layer that first derived them). One object per rule variant and iteration, shared by every
    tuple that run derived, so recording it costs no allocation per tuple; the premises are found
    again, of lower rank, when a proof asks for them (`Model.provenance`)."""

    __slots__ = ("rule", "rank")

    def __init__(self, rule: int, rank: int):
        self.rule, self.rank = rule, rank

    def __repr__(self) -> str:
        return f"Derived(rule {self.rule}, rank {self.rank})"


class Relation:
    __slots__ = ("name", "arity", "facts", "delta", "new", "indexes", "_keys", "_bare")

    def __init__(self, name: str, arity: int):
        self.name = name
        self.arity = arity
        self.facts: dict[tuple, tuple | None] = {}
        self.delta: dict[tuple, tuple | None] = {}
        self.new: dict[tuple, tuple | None] = {}
        self.indexes: dict[tuple[int, ...], dict[object, tuple | dict[tuple, None]]] = {}
        self._keys: dict[tuple[int, ...], itemgetter] = {}
        self._bare: set[tuple[int, ...]] = set()  # the positions of the indexes that keep singles bare

    def __len__(self) -> int:
        return len(self.facts)

    def __repr__(self) -> str:
        return f"Relation({self.name}/{self.arity}: {len(self.facts)} facts)"

    def add_inputs(self, rows, *, share: bool = False) -> None:
        """Add input facts (provenance None); indexes built later see them, existing ones get them now.

        `share`: the relation is never derived, so a frozen `Rows` from a fact file (crl/program/inputs.py),
        which reads as a dict from tuple to None, becomes `facts` itself, uncopied; whatever writes the
        relation later (`insert`, `discard`, more inputs) first takes a dict of its own (`_own`).
        """
        if not self.facts and not self.indexes and share and type(rows) is Rows and rows:
            self.facts = rows
            return
        if not self.facts:  # one dict, not a second one copied into the first: on millions of facts that is the peak
            self.facts = dict.fromkeys(rows)
            for row in self.facts if self.indexes else ():
                self._index_one(row)
            return
        self._own()
        for row in rows:  # a tuple already there keeps its provenance
            if row not in self.facts:
                self.facts[row] = None
                self._index_one(row)

    def _own(self) -> None:
        """Make `facts` a dict of this relation's own before it is written (it may be a shared `Rows`)."""
        if type(self.facts) is not dict:
            self.facts = dict.fromkeys(self.facts)

    def index(self, positions: tuple[int, ...]) -> dict:
        """The hash index on `positions`, built from the current facts the first time it is asked for."""
        idx = self.indexes.get(positions)
        if idx is None:
            idx = {}
            key = itemgetter(*positions)
            self.indexes[positions] = idx
            self._keys[positions] = key
            self._index_rows(idx, key, self.facts, True)
            singles = sum(type(bucket) is not dict for bucket in idx.values())
            if singles and 2 * singles >= len(idx):
                self._bare.add(positions)
            else:
                for k, bucket in idx.items():
                    if type(bucket) is not dict:
                        idx[k] = {bucket: None}
        return idx

    def keeps_bare(self, positions: tuple[int, ...]) -> bool:
        """Whether the index on `positions` (built) maps a key of one tuple to the tuple itself."""
        return positions in self._bare

    @staticmethod
    def rows_at(bucket) -> tuple | dict:
        """The tuples an index holds for a key, from what `index(...).get(key)` gave: none, one, or a bucket."""
        if bucket is None:
            return ()
        return bucket if type(bucket) is dict else (bucket,)

    def rebuild_indexes(self) -> None:
        """Fill every index again from `facts`, in place, after `facts` was written directly (in bulk)."""
        for positions, idx in self.indexes.items():
            idx.clear()
            self._index_rows(idx, self._keys[positions], self.facts, positions in self._bare)

    def insert(self, row: tuple, provenance) -> None:
        """Add one tuple, or replace the provenance of one already there, keeping every index."""
        self._own()
        if row not in self.facts:
            self._index_one(row)
        self.facts[row] = provenance

    def discard(self, row: tuple) -> None:
        """Remove one tuple and its index entries, if present: O(1) per index."""
        self._own()
        if self.facts.pop(row, _ABSENT) is _ABSENT:
            return
        for positions, idx in self.indexes.items():
            k = self._keys[positions](row)
            bucket = idx[k]
            if type(bucket) is not dict:  # the key's one tuple, bare
                del idx[k]
                continue
            del bucket[row]
            if not bucket:
                del idx[k]
            elif len(bucket) == 1 and positions in self._bare:  # one tuple left: bare again
                idx[k] = next(iter(bucket))

    def _index_one(self, row: tuple) -> None:
        for positions, idx in self.indexes.items():
            self._index_rows(idx, self._keys[positions], (row,), positions in self._bare)

    @staticmethod
    def _index_rows(idx: dict, key: itemgetter, rows, bare: bool) -> None:
        get = idx.get
        if not bare:
            for row in rows:
                k = key(row)
                bucket = get(k)
                if bucket is None:
                    idx[k] = {row: None}
                else:
                    bucket[row] = None
            return
        for row in rows:
            k = key(row)
            bucket = get(k)
            if bucket is None:
                idx[k] = row
            elif type(bucket) is dict:
                bucket[row] = None
            else:
                idx[k] = {bucket: None, row: None}

    def advance(self) -> bool:
        """Make the tuples derived in this iteration the delta; report whether there were any."""
        new = self.new
        if not new:
            if self.delta:
                self.delta = {}
            return False
        self.facts.update(new)
        for positions, idx in self.indexes.items():
            self._index_rows(idx, self._keys[positions], new, positions in self._bare)
        self.delta = new
        self.new = {}
        return True
