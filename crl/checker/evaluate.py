"""The closed world a negated literal is checked against: extensions, and models recomputed from the rules.

Owns: `Relation` (a set of tuples with indexes built on first use), `match` (an atom against a tuple), and
`Models`, the checker's own small stratified evaluator. It knows nothing of nodes and shares no code with crl's
engine. `Models.relation(p)` is the complete set of p's facts: for an input predicate (no rule has it as head) its
extension; for a derived one the model of p's dependency cone (p and every predicate it depends on, through
positive or negated atoms, transitively), computed from the embedded rules of the cone and the extensions of all
its predicates. A predicate of the cone without an extension, an unsafe rule, negation inside a recursive
component, or an arithmetic error rejects the proof.

Invariant: `memo[p]` is final once set. Components of the cone (strongly connected, by Kosaraju's two passes) are
evaluated dependencies first, so everything a component reads outside itself is already in `memo`. Within a
component evaluation is semi-naive rather than naive, only so that a long recursive chain costs linear rather than
quadratic time: round 1 evaluates every rule on the full relations; round k evaluates each rule once per positive
atom over the component, with that atom reading only the facts new in round k-1 and the others reading everything.
A derivation whose premises are all older than round k-1 was found in an earlier round, so nothing is missed.
"""

from __future__ import annotations

from crl.checker.schema import Atom, Cmp, Var
from crl.checker.terms import Reject, holds, render_literal, value, variables

# Limits on the work for one proof, so that a hostile cone (an infinite model, a huge cross product) is rejected
# in seconds rather than run for ever; a proof that needs more is reported invalid, naming the limit.
MAX_FACTS = 1_000_000
MAX_JOIN_STEPS = 10_000_000


class Relation:
    """A set of argument tuples; `lookup` indexes it by the positions a pattern binds, building each index once.

    Invariant: every index holds exactly the tuples of its arity, keyed by their values at its positions.

    >>> r = Relation([("a", "b"), ("a", "c"), ("b", "c")])
    >>> sorted(r.lookup(("a", None))), r.lookup(("b", "c")), r.lookup((None,))
    ([('a', 'b'), ('a', 'c')], [('b', 'c')], [])
    """

    def __init__(self, tuples=()):
        self.tuples: set[tuple] = set()
        self._indexes: dict[tuple, dict[tuple, list]] = {}
        for t in tuples:
            self.add(t)

    def add(self, t: tuple) -> None:
        if t in self.tuples:
            return
        self.tuples.add(t)
        for (arity, positions), index in self._indexes.items():
            if len(t) == arity:
                index.setdefault(tuple(t[i] for i in positions), []).append(t)

    def lookup(self, pattern: tuple) -> list:
        """The tuples equal to `pattern` at every position where it is not None (and of its arity)."""
        positions = tuple(i for i, v in enumerate(pattern) if v is not None)
        return self.select(len(pattern), positions, tuple(pattern[i] for i in positions))

    def select(self, arity: int, positions: tuple, key: tuple) -> list:
        """The tuples of `arity` whose values at `positions` (increasing) are `key`."""
        if len(positions) == arity:
            return [key] if key in self.tuples else []
        index = self._indexes.get((arity, positions))
        if index is None:
            index = self._indexes[(arity, positions)] = {}
            for t in self.tuples:
                if len(t) == arity:
                    index.setdefault(tuple(t[i] for i in positions), []).append(t)
        return index.get(key, [])

    def find(self, args: tuple, subst: dict) -> tuple | None:
        """A tuple the atom arguments `args` match under `subst` (unbound variables match anything), or None."""
        for t in self.lookup(pattern_of(args, subst)):
            if match(args, t, subst) is not None:
                return t
        return None


class Join:
    """How an atom's arguments read tuples under a substitution that binds exactly `bound`, worked out once per
    rule rather than per tuple: the positions whose values the substitution knows (constants and bound variables)
    are the key of an index lookup, the others bind variables, and a free variable that occurs twice needs equal
    values at both positions. `extend` agrees with `match` on every tuple `candidates` gives.

    >>> X, Y = Var("X"), Var("Y")
    >>> join = Join((X, Y, Y, "c"), {"X"})
    >>> r = Relation([("a", "b", "b", "c"), ("a", "b", "d", "c"), ("e", "b", "b", "c")])
    >>> [join.extend({"X": "a"}, t) for t in sorted(join.candidates(r, {"X": "a"}))], join.first(r, {"X": "e"})
    ([{'X': 'a', 'Y': 'b'}, None], ('e', 'b', 'b', 'c'))
    """

    def __init__(self, args: tuple, bound):
        self.arity = len(args)
        self.positions = tuple(i for i, a in enumerate(args) if not isinstance(a, Var) or a.name in bound)
        self.key = tuple(args[i] for i in self.positions)  # constants and bound variables
        self.binds, self.same, first = [], [], {}
        for i, a in enumerate(args):
            if isinstance(a, Var) and a.name not in bound:
                if a.name in first:
                    self.same.append((first[a.name], i))
                else:
                    first[a.name] = i
                    self.binds.append((i, a.name))

    def candidates(self, relation: Relation, subst: dict) -> list:
        """The tuples of `relation` that agree with `subst` at the key positions."""
        key = tuple([subst[k.name] if type(k) is Var else k for k in self.key])
        return relation.select(self.arity, self.positions, key)

    def extend(self, subst: dict, t: tuple) -> dict | None:
        """`subst` extended by a candidate's values of the free variables, or None if a repeated one differs."""
        for i, j in self.same:
            if t[i] != t[j]:
                return None
        if not self.binds:
            return subst
        out = dict(subst)
        for i, name in self.binds:
            out[name] = t[i]
        return out

    def first(self, relation: Relation, subst: dict) -> tuple | None:
        """The first tuple of `relation` the arguments match under `subst`, or None: `Relation.find`, planned."""
        for t in self.candidates(relation, subst):
            if all(t[i] == t[j] for i, j in self.same):
                return t
        return None


def pattern_of(args: tuple, subst: dict) -> tuple:
    return tuple(subst.get(a.name) if isinstance(a, Var) else a for a in args)


def match(args: tuple, t: tuple, subst: dict) -> dict | None:
    """`subst` extended so that the atom arguments `args` equal `t`, or None if they cannot.

    >>> match((Var("X"), Var("X")), ("a", "a"), {}), match((Var("X"), "b"), ("a", "c"), {})
    ({'X': 'a'}, None)
    """
    if len(args) != len(t):
        return None
    out = subst
    for arg, const in zip(args, t):
        if isinstance(arg, Var):
            bound = out.get(arg.name)
            if bound is None:
                out = dict(out) if out is subst else out
                out[arg.name] = const
            elif bound != const:
                return None
        elif arg != const:
            return None
    return out


class _Plan:
    """How to evaluate one rule: its positive atoms, then its comparisons in an order where each either tests
    bound values or binds a bare variable (`Y = X + 1`), then its negated atoms."""

    def __init__(self, rule):
        self.rule = rule
        self.positives = [lit for lit in rule.body if isinstance(lit, Atom) and not lit.negated]
        self.negatives = [lit for lit in rule.body if isinstance(lit, Atom) and lit.negated]
        bound = set().union(*(variables(atom) for atom in self.positives))
        self.steps = []  # (comparison, variable it binds or None, the expression bound to it)
        pending = [lit for lit in rule.body if isinstance(lit, Cmp)]
        while pending:
            for cmp in pending:
                step = _plan_step(cmp, bound)
                if step is not None:
                    self.steps.append(step)
                    bound |= variables(cmp)
                    pending.remove(cmp)
                    break
            else:
                free = sorted(variables(pending[0]) - bound)
                raise Reject(f"rule {rule.id}: {free[0]} in {render_literal(pending[0])} is not bound")
        free = sorted(variables(rule.head) - bound)
        if free:
            raise Reject(f"rule {rule.id}: {free[0]} in the head is not bound")
        seen = set()  # positive atom i is read by a substitution binding the variables of atoms 0..i-1
        self.joins = []
        for atom in self.positives:
            self.joins.append(Join(atom.args, seen))
            seen = seen | variables(atom)
        self.negated = [(atom.pred, Join(atom.args, bound)) for atom in self.negatives]

    def solutions(self, sources: list, negated, count):
        """Every substitution satisfying the body, positive atom i reading `sources[i]`, negated atoms reading
        `negated(pred)`; `count(n)` is told how many candidate tuples each lookup returns."""
        stack = [(0, {})]
        while stack:
            i, subst = stack.pop()
            if i < len(self.joins):
                join = self.joins[i]
                candidates = join.candidates(sources[i], subst)
                count(len(candidates))
                for t in candidates:
                    extended = join.extend(subst, t)
                    if extended is not None:
                        stack.append((i + 1, extended))
                continue
            subst = self._compare(subst)
            if subst is not None and all(join.first(negated(pred), subst) is None for pred, join in self.negated):
                yield subst

    def _compare(self, subst: dict) -> dict | None:
        """`subst` extended by the binding comparisons, or None if a test fails."""
        subst = dict(subst)
        for cmp, target, expression in self.steps:
            if target is not None:
                subst[target] = value(expression, subst)
            elif not holds(cmp.op, value(cmp.left, subst), value(cmp.right, subst)):
                return None
        return subst


def _plan_step(cmp: Cmp, bound: set):
    if variables(cmp) <= bound:
        return cmp, None, None
    if cmp.op == "=":
        for target, expression in ((cmp.left, cmp.right), (cmp.right, cmp.left)):
            if isinstance(target, Var) and target.name not in bound and variables(expression) <= bound:
                return cmp, target.name, expression
    return None


class Models:
    """The complete relations of predicates, computed on first request from a proof's rules and extensions."""

    def __init__(self, rules: tuple, extensions: dict):
        self.extensions = extensions
        self.rules_by_head: dict[str, list] = {}
        self.depends: dict[str, set] = {}
        for rule in rules:
            self.rules_by_head.setdefault(rule.head.pred, []).append(rule)
            deps = self.depends.setdefault(rule.head.pred, set())
            deps.update(lit.pred for lit in rule.body if isinstance(lit, Atom))
        self.memo: dict[str, Relation] = {}
        self.facts = 0
        self.join_steps = 0

    def relation(self, pred: str) -> Relation:
        """The complete relation of `pred`, computing its cone if needed.

        >>> from crl.checker.schema import Rule
        >>> reach = Rule(0, "", Atom("r", (Var("X"),)), (Atom("e", (Var("X"),)),))
        >>> sorted(Models((reach,), {"e": {("a",)}, "r": set()}).relation("r").tuples)
        [('a',)]
        """
        if pred not in self.memo:
            cone = self._cone(pred)
            for p in sorted(cone):
                if p not in self.extensions:
                    needs = "" if p == pred else f", which the cone of {pred} needs"
                    raise Reject(f"the proof lacks the extension of {p}{needs}")
            for component in self._components(cone):
                self._evaluate(component, pred)
        return self.memo[pred]

    def _cone(self, pred: str) -> set:
        """`pred` and everything it depends on, stopping at predicates already in memo."""
        cone, stack = {pred}, [pred]
        while stack:
            for dep in self.depends.get(stack.pop(), ()):
                if dep not in cone and dep not in self.memo:
                    cone.add(dep)
                    stack.append(dep)
        return cone

    def _components(self, cone: set) -> list:
        """The strongly connected components of the cone, each after every component it depends on."""
        feeds = {p: set() for p in cone}
        for p in cone:
            for dep in self.depends.get(p, ()):
                if dep in cone:
                    feeds[dep].add(p)
        finished = _postorder(sorted(cone), feeds)
        depends = {p: [d for d in sorted(self.depends.get(p, ())) if d in cone] for p in cone}
        assigned, components = set(), []
        for root in reversed(finished):
            if root not in assigned:
                component = _postorder([root], depends, assigned)
                components.append(sorted(component))
        return components

    def _evaluate(self, component: list, top: str) -> None:
        members = set(component)
        rules = [rule for p in component for rule in self.rules_by_head.get(p, ())]
        for rule in rules:
            for lit in rule.body:
                if isinstance(lit, Atom) and lit.negated and lit.pred in members:
                    raise Reject(f"the cone of {top} has negation through recursion: rule {rule.id} negates "
                                 f"{lit.pred}, which depends on {rule.head.pred}")
        try:
            plans = [_Plan(rule) for rule in rules]
        except Reject as err:
            raise Reject(f"the cone of {top} has an unsafe rule: {err}") from None
        model = {p: Relation(self.extensions[p]) for p in component}

        def full(p):
            return model[p] if p in members else self.memo[p]

        delta = None
        while True:
            new = {p: set() for p in component}
            for plan in plans:
                for sources in _variants(plan, members, full, delta):
                    try:
                        for subst in plan.solutions(sources, self.memo.__getitem__, self._count):
                            t = tuple(value(arg, subst) for arg in plan.rule.head.args)
                            if t not in model[plan.rule.head.pred].tuples:
                                new[plan.rule.head.pred].add(t)
                    except Reject as err:
                        raise Reject(f"evaluating the cone of {top}: rule {plan.rule.id}: {err}") from None
            if not any(new.values()):
                break
            for p, tuples in new.items():
                self.facts += len(tuples)
                for t in tuples:
                    model[p].add(t)
            if self.facts > MAX_FACTS:
                raise Reject(f"the cone of {top} derives more than {MAX_FACTS} facts, the checker's limit")
            delta = {p: Relation(tuples) for p, tuples in new.items()}
        self.memo.update(model)

    def _count(self, candidates: int) -> None:
        self.join_steps += candidates
        if self.join_steps > MAX_JOIN_STEPS:
            raise Reject(f"joins examined more than {MAX_JOIN_STEPS} tuples, the checker's limit")


def _variants(plan: _Plan, members: set, full, delta):
    """The relation each positive atom reads: all full in round 1, then one delta atom over the component."""
    if delta is None:
        yield [full(atom.pred) for atom in plan.positives]
        return
    for i, atom in enumerate(plan.positives):
        if atom.pred in members:
            yield [delta[a.pred] if j == i else full(a.pred) for j, a in enumerate(plan.positives)]


def _postorder(roots: list, edges: dict, seen: set | None = None) -> list:
    """Nodes reachable from `roots` along `edges` and not in `seen`, in depth-first finishing order; adds them
    to `seen`. Iterative, so a long chain of predicates cannot exhaust Python's stack."""
    seen = set() if seen is None else seen
    order = []
    for root in roots:
        if root in seen:
            continue
        seen.add(root)
        stack = [(root, iter(sorted(edges[root])))]
        while stack:
            node, children = stack[-1]
            for child in children:
                if child not in seen:
                    seen.add(child)
                    stack.append((child, iter(sorted(edges[child]))))
                    break
            else:
                stack.pop()
                order.append(node)
    return order
