"""Goal-directed stopping for incremental maintenance: where a maintained layer stops, and what
the model of a stopped search shows.

Owns: `Goal`, the hook a maintained layer (crl/engine/maintain.py) calls while it handles its
queue, `Pending` (a layer above a stopped one, not evaluated), and `BoundedModel`, the model
whose stopped layers show only the facts within their bound. Does not own: ranks, candidates
or the queue (maintain.py's `_Layer`), nor deciding which predicate to stop at (the caller).

Invariant (what makes a stopped maintained model equal a stopped evaluation from scratch):
a layer holding the stop predicate stops once no queued key is below i, the least rank of the
predicate's facts (or 1); every fact of rank <= i is then exactly as from scratch, and the
model shows only those. The queue keeps the rest for the next update. When nothing was first
derived in iteration i, evaluation from scratch would have reached its fixpoint instead of
stopping, so the bound is lifted (infinite) and the layer counts as complete.
"""

from __future__ import annotations

from collections import Counter

from crl.engine.model import Model
from crl.engine.relation import Relation

INF = float("inf")


class Goal:
    """When a layer holding the stop predicate may stop its search, and the bound it stopped at.

    The layer reports each fact it settles (`settled`) and asks before each key of its queue
    (`reached`); `finish` fixes the bound once its queue is handled. `least` may be stale low
    (a goal fact may have been raised or removed since), never stale high: `reached` looks
    again before it says stop.
    """

    def __init__(self, pred: str, ranks: dict[tuple, int], histograms: list[Counter]):
        self.pred = pred
        self.ranks = ranks            # the layer's rank of every fact of `pred` (read only)
        self.histograms = histograms  # rank -> how many facts, for each predicate of the layer
        self.least = INF              # the least rank of `pred`'s facts
        self.bound = INF              # facts of rank above it are not shown (INF: the layer is complete)

    def limit(self):
        """The key above which the search may stop (at least 1)."""
        return max(1, self.least)

    def settled(self, pred: str, value) -> None:
        if pred == self.pred and value < self.least:
            self.least = value

    def reached(self, key) -> bool:
        """Whether the search may stop before handling `key`."""
        if key <= self.limit():
            return False
        self.least = min(self.ranks.values()) if self.ranks else INF  # it may have risen
        return key > self.limit()

    def start(self) -> bool:
        """After a search from scratch that stopped early: fix the bound it stopped at; whether it did."""
        if not self.ranks:
            return False
        self.least = min(self.ranks.values())
        self.bound = self.limit()
        return True

    def finish(self) -> None:
        """After an update: the bound the search stopped at, or INF if it reached its fixpoint."""
        self.least = min(self.ranks.values()) if self.ranks else INF
        self.bound = self.limit()
        if self.bound != INF and not any(counts[self.bound] for counts in self.histograms):
            # Nothing was first derived in the iteration the goal was seen in: a from-scratch
            # evaluation would have found its fixpoint there instead of stopping.
            self.bound = INF


class Pending:
    """A layer not evaluated (it is above a layer that stopped at its goal): it shows its input facts only."""

    goal = None
    bound = INF

    def __init__(self, layer):
        self.layer = layer
        self.preds: list[str] = []


class BoundedModel(Model):
    """A model whose stopped layers show only the facts of rank within their bound.

    `bounds`: pred -> (bound, the rank of each fact, rank -> how many facts), for the
    predicates of stopped layers; every other predicate reads as in `Model`.
    """

    def __init__(self, program, relations, bounds, *, complete):
        super().__init__(program, relations, proofs=True, complete=complete)
        self._bounds = bounds
        self._views: dict[str, Relation] = {}

    def relation(self, pred: str):
        full = super().relation(pred)
        if pred not in self._bounds:
            return full
        view = self._views.get(pred)
        if view is None:
            bound, ranks, _ = self._bounds[pred]
            view = Relation(pred, full.arity)
            for row, prov in full.facts.items():
                if ranks.get(row, INF) <= bound:
                    view.insert(row, prov)
            self._views[pred] = view
        return view

    def count(self, pred: str) -> int:
        if pred not in self._bounds:
            return super().count(pred)
        bound, _, histogram = self._bounds[pred]
        return sum(c for r, c in histogram.items() if r <= bound)

    def facts(self, pred: str) -> set[tuple]:
        if pred not in self._bounds:
            return super().facts(pred)
        return set(self.relation(pred).facts)

    def relations(self) -> dict[str, set[tuple]]:
        return {pred: self.facts(pred) for pred in self.program.arities}

    def contains(self, pred: str, args: tuple) -> bool:
        if pred not in self._bounds:
            return super().contains(pred, args)
        bound, ranks, _ = self._bounds[pred]
        return ranks.get(tuple(args), INF) <= bound

    def provenance(self, pred: str, args: tuple):
        if type(args) is not tuple:
            args = tuple(args)
        bounded = self._bounds.get(pred)
        if bounded is not None and bounded[1].get(args, INF) > bounded[0]:
            raise KeyError((pred, args))
        return super().provenance(pred, args)
