"""Incremental maintenance: the model of a program kept up to date as its input facts change.

Owns: `Maintained`. Build it from a program (it evaluates it once, semi-naively), then call
`update(add=..., remove=...)` with input facts; it returns the model of the changed program,
provenance included, after work proportional to what the change affects rather than to the
whole model. It owns its program (each update replaces it with the changed copy) and its
relations, which it changes only through `Relation.insert` and `Relation.discard`.
Does not own: deciding what changed (a caller such as the replanner knows), nor stopping at
a goal (crl/engine/bounded.py: the `Goal` hook a layer asks before each key of its queue, and
the model that shows a stopped search).

What is maintained. Within its layer, a derived fact's *rank* is the iteration of semi-naive
evaluation that first derives it: 1 + the least, over the fact's derivations, of the greatest
rank among the derivation's premises from the same layer (0 for input facts and facts of
lower layers, so a rule reading only those gives rank 1). The recorded provenance is a
derivation achieving the rank, so every proof extracted stays of minimal height, exactly as
from scratch. Keeping ranks up to date under changes is a dynamic shortest-path problem on the
derivation hypergraph (1 + max is a "strict weakly superior function"); this is Ramalingam
and Reps' DynamicSWSF-FP algorithm (J. Algorithms 21, 1996):

- every fact has its settled rank (or none: not in the model) and, when that may be wrong, a
  candidate: the best derivation found so far and its value;
- inconsistent facts wait in a priority queue keyed by min(rank, candidate) and are handled
  in key order: a fact whose candidate is lower is settled there, and offers each derivation
  it takes part in to that derivation's conclusion; a fact whose candidate is higher (its
  derivation was lost) leaves the model, and it and every fact whose recorded derivation used
  it look for their best remaining derivation (the "head" probes of compile.py).

Changes of lower layers reach a layer as changed premises: a removed fact (or an added one,
under `not`) invalidates the derivations it took part in, found by probing in the state before
the change; an added one (or a removed one, under `not`) offers new derivations.

Goal-directed stopping. With `stop_when`, the layer holding that predicate gets a `Goal`
(crl/engine/bounded.py), which says when its queue may stop and what bound the model shows;
layers above a stopped layer are not evaluated (`Pending`), as from scratch.

Cost: an update costs the probes of the facts whose rank or provenance changes (and of their
consumers), each a join with one tuple bound, plus O(log q) per queue operation.
"""

from __future__ import annotations

import heapq
from collections import Counter

from crl import collector
from crl.engine.bounded import INF, BoundedModel, Goal, Pending
from crl.engine.compile import compile_probe
from crl.engine.evaluate import evaluate
from crl.engine.model import Model
from crl.engine.relation import Relation
from crl.errors import UsageError
from crl.program import Program
from crl.syntax import nodes as n


class Maintained:
    """A program's model, updated in place as input facts are added and removed.

    >>> from crl.program import Program
    >>> m = Maintained(Program.from_text("e(1,2). e(2,3). p(X,Y) :- e(X,Y). p(X,Z) :- p(X,Y), e(Y,Z)."))
    >>> sorted(m.model.facts("p"))
    [(1, 2), (1, 3), (2, 3)]
    >>> sorted(m.update(remove={"e": [(2, 3)]}, add={"e": [(3, 4)]}).facts("p"))
    [(1, 2), (3, 4)]
    """

    def __init__(self, program: Program, *, goals=None, stop_when: str | None = None):
        self.program = program
        self.stop_when = stop_when
        self.work = 0  # facts settled or removed by the last update
        self.touched: set[tuple[str, tuple]] = set()  # facts whose rank, presence or derivation it changed
        self.scope = program.strata.cone(goals) if goals is not None else None
        self.inputs = {pred: set(rows) for pred, rows in program.facts.items()}
        layers = [layer for layer in program.strata.layers
                  if self.scope is None or layer.predicates & self.scope]
        derived = {pred for layer in layers for pred in layer.predicates}
        with collector.paused():
            kept = [p for p in derived if self.scope is None or p in self.scope]
            first = evaluate(program, goals=goals, stop_when=stop_when, history=kept)
            self.relations: dict[str, Relation] = {pred: first.relation(pred) for pred in program.arities}
            self.layers: list[_Layer | Pending] = []
            evaluated = {s.index for s in first.stats.layers}
            for layer in layers:
                if layer.index in evaluated:
                    state = _Layer(self, layer)
                    state.adopt(first.history)
                    if state.goal is not None and not first.complete and state.goal.start():
                        state.resume(state.goal.bound)  # the search stopped after that iteration
                    self.layers.append(state)
                else:
                    self.layers.append(Pending(layer))  # above a stopped layer: evaluated when needed
        self.model = self._model()

    def update(self, add=None, remove=None) -> Model:
        """Add and remove input facts (`{pred: rows}`); returns the updated model.

        A row both added and removed is added. Rows already present (or absent) are ignored.        """
        checked: list[tuple[int, str, tuple]] = []  # every row checked before anything changes
        for sign, given in ((-1, remove or {}), (1, add or {})):
            for pred, rows in given.items():
                arity = self.program.arities.get(pred, (None,))[0]
                if arity is None:
                    raise UsageError(f"{pred} is not a predicate of this program")
                for row in rows:
                    row = tuple(row)
                    if len(row) != arity:
                        raise UsageError(f"{pred}{row!r} has {len(row)} arguments, {pred} has {arity}")
                    if any(isinstance(v, bool) or not isinstance(v, (int, str)) for v in row):
                        raise UsageError(f"{pred}{row!r}: a value is a symbol (str) or an integer (int)")
                    checked.append((sign, pred, row))
        changes: dict[str, dict[tuple, int]] = {}  # pred -> tuple -> +1 added / -1 removed, net
        for sign, pred, row in checked:
            mine = self.inputs.setdefault(pred, set())
            if (row in mine) == (sign > 0):
                continue
            (mine.add if sign > 0 else mine.discard)(row)
            delta = changes.setdefault(pred, {})
            delta[row] = delta.get(row, 0) + sign
        self.program = self.program.with_facts({pred: _split(delta) for pred, delta in changes.items()})
        self._repair(changes)
        self.model = self._model()
        return self.model

    def _repair(self, changes) -> None:
        with collector.paused():
            pure = {pred: d for pred, d in changes.items() if pred not in self.program.derived()}
            # Input facts of predicates no rule derives change their relation directly; the old
            # state is restored around each layer's probes of lost derivations (see _Layer.update).
            for pred, delta in pure.items():
                _apply(self.relations[pred], delta)
            lower_changes = {pred: _split(delta) for pred, delta in pure.items()}
            stopped = False
            self.work = 0
            self.touched = set()
            for i, state in enumerate(self.layers):
                if stopped:
                    # Above a stopped layer nothing is derived, as from scratch: only input facts.
                    if not isinstance(state, Pending):
                        state.clear()
                        self.layers[i] = state = Pending(state.layer)
                    for pred, delta in changes.items():
                        if pred in state.layer.predicates:
                            _apply(self.relations[pred], delta)
                    continue
                own = {pred: d for pred, d in changes.items() if pred in state.layer.predicates}
                if isinstance(state, Pending):
                    state = self.layers[i] = _Layer(self, state.layer)
                    produced = state.fresh()
                else:
                    produced = state.update(lower_changes, own)
                if state.goal is not None:
                    state.goal.finish()
                lower_changes.update(produced)
                self.work += state.work
                self.touched |= state.touched
                stopped = state.bound != INF

    def ranks(self, pred: str) -> dict[tuple, int]:
        """The facts of a derived predicate in the current model, each with its rank: the
        iteration of its layer's semi-naive evaluation that first derives it (0: an input fact)."""
        for state in self.layers:
            if pred in state.preds:
                return {row: r for row, r in state.rank[pred].items() if r <= state.bound}
        return dict.fromkeys(self.inputs.get(pred, ()), 0) if pred in self.program.derived() else {}

    def _model(self) -> Model:
        bounds = {}
        complete = True
        for state in self.layers:
            if isinstance(state, Pending):
                complete = False
            elif state.bound != INF:
                complete = False
                for pred in state.preds:
                    bounds[pred] = (state.bound, state.rank[pred], state.histogram[pred])
        model = BoundedModel(self.program, self.relations, bounds, complete=complete)
        model.scope = frozenset(self.scope) if self.scope is not None else None
        return model


def _split(delta: dict[tuple, int]) -> tuple[set, set]:
    """A net change (tuple -> +1 added, -1 removed, 0 unchanged) as (added, removed)."""
    return {row for row, sign in delta.items() if sign > 0}, {row for row, sign in delta.items() if sign < 0}


def _apply(rel: Relation, delta: dict[tuple, int]) -> None:
    """Apply a net change of input facts to a relation."""
    for row, sign in delta.items():
        if sign > 0:
            rel.insert(row, None)
        elif sign < 0:
            rel.discard(row)


class _Probe:
    """A probe of compile.py, compiled the first time it is run: most updates run few of a
    layer's probes, and compiling all of them up front cost about three evaluations from scratch
    of a small program (benchmarks/learn_maintained.py). It reads the relations as they are when
    it runs; an index it builds then covers the facts present and follows every later change."""

    __slots__ = ("clause", "along", "relations", "run")

    def __init__(self, clause, along, relations):
        self.clause, self.along, self.relations, self.run = clause, along, relations, None

    def __call__(self, given, out) -> None:
        if self.run is None:
            self.run = compile_probe(self.clause, self.along, self.relations).run
        self.run(given, out)


class _Layer:
    """One layer's ranks, candidates and queue, and the probes its rules compile to.

    Of stopping at a goal it knows only `goal` (None but in the layer of `stop_when`): asked
    before each key of the queue whether to stop, and told of each fact settled.
    """

    def __init__(self, owner: Maintained, layer):
        self.owner = owner
        self.layer = layer
        scope = owner.scope
        self.preds = [p for p in sorted(layer.predicates) if scope is None or p in scope]
        self.clauses = [c for c in layer.rules if scope is None or c.head.pred in scope]
        rels = owner.relations
        self.relations = rels
        self.rank: dict[str, dict[tuple, int]] = {p: {} for p in self.preds}
        self.histogram: dict[str, Counter] = {p: Counter() for p in self.preds}
        self.candidate: dict[tuple[str, tuple], tuple] = {}
        self.queue: list = []
        self.count = 0  # queue entries pushed: the tie-breaker that keeps heap entries comparable
        self._begin()
        stop = owner.stop_when
        self.goal = Goal(stop, self.rank[stop], [self.histogram[p] for p in self.preds]) if stop in self.rank else None
        mine = set(self.preds)
        # For each predicate: (conclusion predicate, probe, negated) for every body literal over it.
        self.forward: dict[str, list] = {}
        self.backward: dict[str, list] = {p: [] for p in self.preds}
        self.same: dict[int, list[tuple[int, str]]] = {}
        for clause in self.clauses:
            positives = [lit for lit in clause.body if isinstance(lit, n.Atom)]
            self.same[clause.id] = [(k + 1, atom.pred) for k, atom in enumerate(positives) if atom.pred in mine]
            self.backward[clause.head.pred].append(_Probe(clause, "head", rels))
            for i, lit in enumerate(clause.body):
                if isinstance(lit, (n.Atom, n.Negation)):
                    atom = lit if isinstance(lit, n.Atom) else lit.atom
                    probe = _Probe(clause, i, rels)
                    self.forward.setdefault(atom.pred, []).append((clause.head.pred, probe, isinstance(lit, n.Negation)))

    @property
    def bound(self):
        """The rank above which this layer's facts are not shown: its goal's bound (INF: complete)."""
        return self.goal.bound if self.goal is not None else INF

    # -- set-up ---------------------------------------------------------------------------

    def adopt(self, history: dict[str, list[dict]]) -> None:
        """Take over the ranks of a from-scratch evaluation (its per-iteration deltas)."""
        for pred in self.preds:
            ranks, counts = self.rank[pred], self.histogram[pred]
            for row in self.owner.inputs.get(pred, ()):
                ranks[row] = 0
                counts[0] += 1
            for i, delta in enumerate(history.get(pred, ()), start=1):
                for row in delta:
                    ranks[row] = i
                counts[i] += len(delta)

    def resume(self, after: int) -> None:
        """Continue a search that stopped after iteration `after`: offer what its last facts derive."""
        for pred in self.preds:
            frontier = [row for row, r in self.rank[pred].items() if r == after]
            self._offer(pred, frontier)

    def fresh(self) -> dict:
        """Evaluate this layer from nothing over the current lower relations (it was never needed before)."""
        for pred in self.preds:  # a layer not evaluated holds its input facts, as they were
            rel, inputs = self.relations[pred], self.owner.inputs.get(pred, ())
            for row in [row for row in rel.facts if row not in inputs]:
                rel.discard(row)
        for pred in self.preds:
            for row in self.owner.inputs.get(pred, ()):
                self._relax(pred, row, 0, None)
        for clause in self.clauses:
            out: list = []
            compile_probe(clause, None, self.relations).run((), out)
            for row, prov in out:
                self._relax(clause.head.pred, row, self._value(prov), prov)
        self._begin()
        self._run()
        return self._produced()

    def clear(self) -> None:
        """Remove every derived fact of this layer, keeping the input facts."""
        for pred in self.preds:
            rel, inputs = self.relations[pred], self.owner.inputs.get(pred, ())
            for row in list(rel.facts):
                if row not in inputs:
                    rel.discard(row)
                else:
                    rel.insert(row, None)

    # -- one update -----------------------------------------------------------------------

    def update(self, lower: dict[str, tuple[set, set]], own: dict[str, dict[tuple, int]]) -> dict:
        """Repair this layer after lower predicates changed (added, removed) and its own input facts did."""
        self._begin()
        relevant = {pred: ch for pred, ch in lower.items() if pred in self.forward and (ch[0] or ch[1])}
        # Derivations lost: probe in the state before the change, so that a derivation using
        # two changed facts is found from either of them.
        suspects: list[tuple[str, tuple, tuple]] = []
        held = self._undo(relevant)
        for pred, (added, removed) in relevant.items():
            for head, probe, negated in self.forward[pred]:
                given = list(added if negated else removed)
                if not given:
                    continue
                out: list = []
                probe(given, out)
                suspects.extend((head, row, prov) for row, prov in out)
        self._redo(relevant, held)
        for pred, rows in own.items():
            for row, sign in rows.items():
                if sign > 0:
                    self._relax(pred, row, 0, None)
                elif sign < 0:
                    suspects.append((pred, row, None))
        for head, row, prov in suspects:
            if self._recorded(head, row, prov):
                self._recompute(head, row)
        # Derivations gained.
        for pred, (added, removed) in relevant.items():
            for head, probe, negated in self.forward[pred]:
                given = list(removed if negated else added)
                if not given:
                    continue
                out = []
                probe(given, out)
                for row, prov in out:
                    self._relax(head, row, self._value(prov), prov)
        self._run()
        return self._produced()

    def _undo(self, changes) -> dict:
        """Put the changed lower relations back into their state before the change; returns the
        provenance of the added facts, which `_redo` puts back."""
        held = {}
        for pred, (added, removed) in changes.items():
            rel = self.relations[pred]
            for row in added:
                held[(pred, row)] = rel.facts.get(row)
                rel.discard(row)
            for row in removed:
                rel.insert(row, None)
        return held

    def _redo(self, changes, held: dict) -> None:
        for pred, (added, removed) in changes.items():
            rel = self.relations[pred]
            for row in removed:
                rel.discard(row)
            for row in added:
                rel.insert(row, held[(pred, row)])

    # -- the algorithm ----------------------------------------------------------------------

    def _begin(self) -> None:
        """Start an update: its net changes, its work and the facts it touches are counted afresh."""
        self.changes: dict[str, dict[tuple, int]] = {}
        self.work = 0
        self.touched: set[tuple[str, tuple]] = set()

    def _value(self, prov) -> int:
        if prov is None:
            return 0
        best = 0
        for k, pred in self.same[prov[0]]:
            r = self.rank[pred][prov[k]]
            if r > best:
                best = r
        return best + 1

    def _recorded(self, pred: str, row: tuple, prov) -> bool:
        """Whether `prov` is the derivation recorded for the fact (settled or candidate)."""
        cand = self.candidate.get((pred, row))
        if cand is not None and cand[1] == prov:
            return True
        facts = self.relations[pred].facts
        return row in facts and facts[row] == prov

    def _best(self, pred: str, row: tuple):
        if row in self.owner.inputs.get(pred, ()):
            return 0, None
        best, best_prov = INF, None
        for probe in self.backward[pred]:
            out: list = []
            probe((row,), out)
            for _, prov in out:
                v = self._value(prov)
                if v < best:
                    best, best_prov = v, prov
        return best, best_prov

    def _push(self, key, pred: str, row: tuple) -> None:
        self.count += 1
        heapq.heappush(self.queue, (key, self.count, pred, row))

    def _relax(self, pred: str, row: tuple, value, prov) -> None:
        cand = self.candidate.get((pred, row))
        rank = self.rank[pred].get(row, INF)
        current = cand[0] if cand is not None else rank
        if value < current:
            self.candidate[(pred, row)] = (value, prov)
            self._push(min(value, rank), pred, row)

    def _recompute(self, pred: str, row: tuple) -> None:
        value, prov = self._best(pred, row)
        rank = self.rank[pred].get(row, INF)
        if value == rank:
            self.candidate.pop((pred, row), None)
            if rank != INF:
                self._reprove(pred, row, prov)
            return
        self.candidate[(pred, row)] = (value, prov)
        self._push(min(value, rank), pred, row)

    def _offer(self, pred: str, rows) -> None:
        """Offer every derivation the settled facts take part in to its conclusion."""
        relax, value = self._relax, self._value
        for head, probe, negated in self.forward.get(pred, ()):
            if negated:
                continue
            out: list = []
            probe(rows, out)
            for conclusion, prov in out:
                relax(head, conclusion, value(prov), prov)

    def _run(self) -> None:
        """Handle the queue in key order, every fact of one key together, until done or until
        the layer's goal (if it has one) says it may stop.

        Facts of one key are independent of each other (a derivation's conclusion ranks above
        its premises), so each kind is handled as a batch, and each probe runs once per batch.
        Lowered facts are settled (and their derivations offered) before raised ones are
        probed for the derivations they take part in, so that those probes see the new facts.
        """
        queue, candidate, goal = self.queue, self.candidate, self.goal
        while queue:
            key = queue[0][0]
            if goal is not None and goal.reached(key):
                break
            lowered: dict[str, list] = {}
            raised: list[tuple[str, tuple, int]] = []
            while queue and queue[0][0] == key:
                _, _, pred, row = heapq.heappop(queue)
                cand = candidate.get((pred, row))
                if cand is None:
                    continue
                value, prov = cand
                rank = self.rank[pred].get(row, INF)
                if min(value, rank) != key:
                    continue  # a later entry for the same fact holds its current key
                del candidate[(pred, row)]
                if value < rank:
                    self._settle(pred, row, value, prov, rank)
                    lowered.setdefault(pred, []).append(row)
                elif value > rank:
                    raised.append((pred, row, rank))
                else:
                    self._reprove(pred, row, prov)
            for pred, rows in lowered.items():
                self._offer(pred, rows)
            if raised:
                users: list = []
                by_pred: dict[str, list] = {}
                for pred, row, _ in raised:
                    by_pred.setdefault(pred, []).append(row)
                for pred, rows in by_pred.items():
                    for head, probe, negated in self.forward.get(pred, ()):
                        if not negated:
                            out: list = []
                            probe(rows, out)
                            users.extend((head, conclusion, p) for conclusion, p in out)
                for pred, row, rank in raised:
                    self._unsettle(pred, row, rank)
                for pred, row, _ in raised:
                    self._recompute(pred, row)
                for head, conclusion, p in users:
                    if self._recorded(head, conclusion, p):
                        self._recompute(head, conclusion)

    def _reprove(self, pred: str, row: tuple, prov) -> None:
        """Record another derivation of the same rank for a settled fact."""
        rel = self.relations[pred]
        if rel.facts[row] != prov:
            rel.insert(row, prov)
            self.touched.add((pred, row))

    def _settle(self, pred: str, row: tuple, value, prov, old) -> None:
        self.work += 1
        self.touched.add((pred, row))
        self.relations[pred].insert(row, prov)
        counts = self.histogram[pred]
        if old != INF:
            counts[old] -= 1
        else:
            self._note(pred, row, 1)
        counts[value] += 1
        self.rank[pred][row] = value
        if self.goal is not None:
            self.goal.settled(pred, value)

    def _unsettle(self, pred: str, row: tuple, old) -> None:
        self.work += 1
        self.touched.add((pred, row))
        self.relations[pred].discard(row)
        del self.rank[pred][row]
        self.histogram[pred][old] -= 1
        self._note(pred, row, -1)

    def _note(self, pred: str, row: tuple, sign: int) -> None:
        delta = self.changes.setdefault(pred, {})
        total = delta.get(row, 0) + sign
        if total:
            delta[row] = total
        else:
            delta.pop(row, None)

    def _produced(self) -> dict:
        """This layer's net changes, as (added, removed) per predicate, for the layers above."""
        return {pred: _split(delta) for pred, delta in self.changes.items() if delta}

