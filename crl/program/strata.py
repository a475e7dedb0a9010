"""Strata: the predicate dependency graph, its strongly connected components, and the layers.

Owns: deciding the evaluation order of a program and rejecting negation through recursion
(`cyclic_negation`). Does not own: evaluation.

A *layer* is a set of predicates evaluated together in one semi-naive fixpoint. A predicate's
layer is the number of negations on the longest dependency path into it, so layer k needs
only layers < k complete. Within a layer, positive dependencies are evaluated together, which
is what makes the first derivation of a fact a proof of minimal height (crl/engine relies on
it): evaluating every SCC separately would let a tall premise from an earlier SCC win.

The SCCs are computed here (iterative Tarjan) rather than with networkx: importing networkx
costs 0.3-0.45 s per process on this machine, more than evaluating a 500,000-fact closure.
"""

from __future__ import annotations

from collections import deque
from crl.errors import Frozen, ProgramError, frozen
from crl.program.clauses import Clause
from crl.syntax import nodes as n


@frozen
class Layer(Frozen):
    """Predicates evaluated together in one semi-naive fixpoint, with their rules."""

    index: int
    predicates: frozenset[str]   # derived predicates defined in this layer
    rules: tuple[Clause, ...]
    sccs: tuple[frozenset[str], ...]  # the SCCs of this layer's predicates, in dependency order

    def __init__(self, index: int, predicates: frozenset[str], rules: tuple[Clause, ...],
                 sccs: tuple[frozenset[str], ...]):
        own = self.__dict__
        own["index"] = index
        own["predicates"] = predicates
        own["rules"] = rules
        own["sccs"] = sccs


@frozen
class Edge(Frozen):
    """Why a head predicate depends on a body predicate: the rule and its literal (negated or not)."""

    negative: bool
    clause: Clause
    literal: n.Literal

    def __init__(self, negative: bool, clause: Clause, literal: n.Literal):
        own = self.__dict__
        own["negative"] = negative
        own["clause"] = clause
        own["literal"] = literal


class Graph:
    """Predicate dependencies: an edge body predicate -> head predicate per rule literal."""

    def __init__(self):
        self.succ: dict[str, dict[str, Edge]] = {}
        self.pred: dict[str, set[str]] = {}

    def add_node(self, name: str) -> None:
        self.succ.setdefault(name, {})
        self.pred.setdefault(name, set())

    def add_edge(self, u: str, v: str, edge: Edge) -> None:
        self.add_node(u)
        self.add_node(v)
        old = self.succ[u].get(v)
        if old is None or (edge.negative and not old.negative):
            self.succ[u][v] = edge
        self.pred[v].add(u)

    def has_edge(self, u: str, v: str) -> bool:
        return v in self.succ.get(u, {})

    def ancestors(self, start: str) -> set[str]:
        seen, queue = set(), deque([start])
        while queue:
            for p in self.pred.get(queue.popleft(), ()):
                if p not in seen:
                    seen.add(p)
                    queue.append(p)
        return seen

    def shortest_path(self, source: str, target: str) -> list[str]:
        parent = {source: None}
        queue = deque([source])
        while queue:
            u = queue.popleft()
            if u == target:
                break
            for v in self.succ[u]:
                if v not in parent:
                    parent[v] = u
                    queue.append(v)
        path, node = [], target
        while node is not None:
            path.append(node)
            node = parent[node]
        return path[::-1]

    def sccs(self) -> list[list[str]]:
        """Strongly connected components, each before every component that depends on it.

        Iterative Tarjan: components come out in reverse topological order of the edges
        body -> head, i.e. dependencies last; the list is reversed before returning.
        """
        index: dict[str, int] = {}
        low: dict[str, int] = {}
        on_stack: set[str] = set()
        stack: list[str] = []
        out: list[list[str]] = []
        counter = 0
        for root in self.succ:
            if root in index:
                continue
            work = [(root, iter(self.succ[root]))]
            index[root] = low[root] = counter
            counter += 1
            stack.append(root)
            on_stack.add(root)
            while work:
                node, children = work[-1]
                advanced = False
                for child in children:
                    if child not in index:
                        index[child] = low[child] = counter
                        counter += 1
                        stack.append(child)
                        on_stack.add(child)
                        work.append((child, iter(self.succ[child])))
                        advanced = True
                        break
                    if child in on_stack:
                        low[node] = min(low[node], index[child])
                if advanced:
                    continue
                work.pop()
                if work:
                    parent = work[-1][0]
                    low[parent] = min(low[parent], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    out.append(component)
        out.reverse()
        return out


@frozen
class Strata(Frozen):
    """A program's layers, in evaluation order, and the dependency graph they were cut from."""

    layers: tuple[Layer, ...]
    graph: Graph

    def __init__(self, layers: tuple[Layer, ...], graph: Graph):
        own = self.__dict__
        own["layers"] = layers
        own["graph"] = graph

    def layer_of(self, pred: str) -> int:
        for layer in self.layers:
            if pred in layer.predicates:
                return layer.index
        return 0

    def cone(self, preds) -> set[str]:
        """The given predicates and every predicate they depend on."""
        out = set()
        for pred in preds:
            out |= self.graph.ancestors(pred)
            out.add(pred)
        return out


def dependency_graph(rules: list[Clause], predicates=()) -> Graph:
    graph = Graph()
    for pred in predicates:
        graph.add_node(pred)
    for rule in rules:
        head = rule.head.pred
        graph.add_node(head)
        for lit in rule.body:
            if isinstance(lit, n.Atom):
                graph.add_edge(lit.pred, head, Edge(False, rule, lit))
            elif isinstance(lit, n.Negation):
                graph.add_edge(lit.atom.pred, head, Edge(True, rule, lit))
    return graph


def stratify(rules: list[Clause], predicates=()) -> Strata:
    """Group rules into layers; raise `cyclic_negation` naming the cycle if there is none.

    >>> from crl.program import Program
    >>> [sorted(l.predicates) for l in Program.from_text("p(X) :- q(X), not r(X). r(X) :- s(X).").strata.layers]
    [['r'], ['p']]
    """
    graph = dependency_graph(rules, predicates)
    heads = {rule.head.pred for rule in rules}
    components = graph.sccs()
    member = {p: i for i, comp in enumerate(components) for p in comp}
    for u, targets in graph.succ.items():
        for v, edge in targets.items():
            if edge.negative and member[u] == member[v]:
                _raise_cycle(graph, u, v, edge)
    level: dict[str, int] = {}
    for comp in components:  # dependencies first
        best = 0
        for v in comp:
            for u in graph.pred[v]:
                if member[u] != member[v]:
                    best = max(best, level[u] + (1 if graph.succ[u][v].negative and u in heads else 0))
        for v in comp:
            level[v] = best
    count = max((level[p] for p in heads), default=-1) + 1
    layers = []
    for index in range(count):
        comps = [frozenset(p for p in comp if p in heads) for comp in components
                 if level[comp[0]] == index and any(p in heads for p in comp)]
        preds = frozenset(p for comp in comps for p in comp)
        layer_rules = tuple(rule for rule in rules if rule.head.pred in preds)
        if layer_rules:
            layers.append(Layer(len(layers), preds, layer_rules, tuple(comps)))
    return Strata(tuple(layers), graph)


def _raise_cycle(graph: Graph, negated: str, head: str, edge: Edge) -> None:
    # `head` uses `not negated`, and `negated` depends on `head`: the cycle head ~> negated -(not)-> head.
    path = graph.shortest_path(head, negated)
    cycle = " -> ".join(path) + f" -(not)-> {head}"
    raise ProgramError(
        f"negation through recursion: {head} depends on not {negated}, which depends on {head} (cycle: {cycle})",
        edge.literal.span or edge.clause.span, code="cyclic_negation",
        hint="a negated predicate must be complete before it is used; break the cycle")
