"""Join plans: for each rule and each delta position, the order in which the body is matched.

Owns: `JoinStep` and `plan_rule`: a greedy order in which every positive atom is looked up with
what is already bound (through a hash index on the bound positions, or a membership test
when all are bound), and every comparison and negation runs as soon as its variables are
bound. Does not own: executing plans (compile.py turns them into Python).

The delta atom, when there is one, goes first: it is the smallest input of the iteration.
A full scan happens only for an atom none of whose arguments is bound.
"""

from __future__ import annotations

from dataclasses import dataclass

from crl.program.clauses import Clause
from crl.syntax import nodes as n


@dataclass(frozen=True)
class JoinStep:
    """One body literal in its place in a plan.

    kind: "scan" (loop over matches of a positive atom), "member" (positive atom with every
    argument bound), "absent" (negated atom), "bind" (`X = expr` with X unbound), "solve"
    (`K = X + e` with K and e bound, X not: X = K - e), "test" (a comparison with everything
    bound).
    """

    kind: str
    literal: n.Literal
    body_index: int
    source: str = "facts"                  # "facts" or "delta", for positive atoms
    bound: tuple[int, ...] = ()            # argument positions known before the lookup
    target: str | None = None              # the variable a "bind" or "solve" step binds
    known: n.Term | None = None            # "solve": the bound side of the equation
    solved: n.Term | None = None           # "solve": the target's value, the equation solved for it

    def describe(self) -> str:
        lit = self.literal
        if self.kind == "scan":
            rel = ("Δ" if self.source == "delta" else "") + str(lit)
            how = f"index on {list(self.bound)}" if self.bound else "scan"
            return f"{rel} {how}"
        if self.kind == "member":
            return f"{lit} membership"
        if self.kind == "absent":
            return f"{lit} absence" + (f" via index on {list(self.bound)}" if self.bound and
                                       len(self.bound) < lit.atom.arity else "")
        if self.kind == "bind":
            return f"{lit} binds {self.target}"
        if self.kind == "solve":
            return f"{lit} solved for {self.target} = {self.solved}"
        return f"{lit} test"


def _atom_vars(atom: n.Atom) -> set[str]:
    return {a.name for a in atom.args if isinstance(a, n.Var)}


def _solve(lit: n.Comparison, bound: set[str]):
    """Solve `K = X + e`, `K = e + X`, `K = X - e` or `K = e - X` (either side) for the unbound X.

    Why: `reached(X, Y2) :- reached(X, Y), Y2 = Y - 1, ...` read from its second atom's delta
    knows Y2 and would otherwise scan reached for every Y; solving gives Y = Y2 + 1 and a
    membership test. Returns (X, K, the term for X) or None.
    """
    for known, other in ((lit.left, lit.right), (lit.right, lit.left)):
        if not set(n.variables(known)) <= bound or not isinstance(other, n.Binary) or other.op not in "+-":
            continue
        a, b = other.left, other.right
        if isinstance(a, n.Var) and a.name not in bound and set(n.variables(b)) <= bound:
            return a.name, known, n.Binary("-" if other.op == "+" else "+", known, b)
        if isinstance(b, n.Var) and b.name not in bound and set(n.variables(a)) <= bound:
            return b.name, known, n.Binary("-", known if other.op == "+" else a, a if other.op == "+" else known)
    return None


def plan_rule(clause: Clause, delta_index: int | None, prebound=(), once: bool | None = None) -> list[JoinStep]:
    """The order of the body of `clause` when the atom at `delta_index` reads the delta.

    `prebound`: variables known before the body is matched (the head's, when the derivations
    of a given fact are enumerated). `once`: the plan runs once (default: when no atom reads
    the delta and nothing is prebound, as in a layer's first pass); its outermost loop then
    scans the facts and tests the constants, since building an index for one lookup costs more
    than one pass (5 million input facts: about 0.3 s against 4 s).
    """
    once = delta_index is None and not prebound if once is None else once
    bound: set[str] = set(prebound)
    steps: list[JoinStep] = []
    remaining = list(range(len(clause.body)))

    def place_atom(i: int, source: str) -> None:
        atom = clause.body[i]
        positions = tuple(p for p, a in enumerate(atom.args)
                          if isinstance(a, n.Const) or (isinstance(a, n.Var) and a.name in bound))
        if source == "delta":
            # The delta is scanned whole; constants and bound variables become filters.
            steps.append(JoinStep("scan", atom, i, "delta", ()))
        elif len(positions) == atom.arity:
            steps.append(JoinStep("member", atom, i, "facts", positions))
        elif once and not any(step.kind == "scan" for step in steps):
            steps.append(JoinStep("scan", atom, i, "facts", ()))  # the outermost loop, run once: filtered
        else:
            steps.append(JoinStep("scan", atom, i, "facts", positions))
        bound.update(_atom_vars(atom))
        remaining.remove(i)

    def place_ready() -> None:
        progress = True
        while progress:
            progress = False
            for i in list(remaining):
                lit = clause.body[i]
                if isinstance(lit, n.Negation):
                    needed = {a.name for a in lit.atom.args if isinstance(a, n.Var) and a.name not in clause.existential}
                    if needed <= bound:
                        positions = tuple(p for p, a in enumerate(lit.atom.args)
                                          if isinstance(a, n.Const) or (isinstance(a, n.Var) and a.name in bound))
                        steps.append(JoinStep("absent", lit, i, "facts", positions))
                        remaining.remove(i)
                        progress = True
                elif isinstance(lit, n.Comparison):
                    left, right = set(n.variables(lit.left)), set(n.variables(lit.right))
                    if left <= bound and right <= bound:
                        steps.append(JoinStep("test", lit, i))
                    elif lit.op == "=" and isinstance(lit.left, n.Var) and lit.left.name not in bound and right <= bound:
                        steps.append(JoinStep("bind", lit, i, target=lit.left.name))
                        bound.add(lit.left.name)
                    elif lit.op == "=" and isinstance(lit.right, n.Var) and lit.right.name not in bound \
                            and left <= bound:
                        steps.append(JoinStep("bind", lit, i, target=lit.right.name))
                        bound.add(lit.right.name)
                    elif lit.op == "=" and (solution := _solve(lit, bound)) is not None:
                        target, known, value = solution
                        steps.append(JoinStep("solve", lit, i, target=target, known=known, solved=value))
                        bound.add(target)
                    else:
                        continue
                    remaining.remove(i)
                    progress = True

    place_ready()
    if delta_index is not None:
        place_atom(delta_index, "delta")
        place_ready()
    while remaining:
        atoms = [i for i in remaining if isinstance(clause.body[i], n.Atom)]
        if not atoms:
            break  # only unsafe literals remain; safety checking rules this out
        def score(i: int):
            atom = clause.body[i]
            known = sum(1 for a in atom.args if isinstance(a, n.Const) or (isinstance(a, n.Var) and a.name in bound))
            return (known == atom.arity, known, -atom.arity, -i)
        place_atom(max(atoms, key=score), "facts")
        place_ready()
    return steps
