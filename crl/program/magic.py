"""Goals with constants -> the magic-set transformation of their cone: which facts a proof can need.

Owns: `transform(program, goals) -> Magic`, the program that derives, for each goal's binding
pattern, only the facts relevant to the goals, and `Magic.relevant(model)`, those facts by the
original predicate. `crl prove` evaluates the transformed program without proofs, then the
original program with proofs keeping only the relevant facts (crl/engine/evaluate.py's `keep`),
so its proofs are ordinary proofs of the original program (docs/performance.md, "Goal-directed
proofs"). Does not own evaluating either program (crl/engine/) or the proofs (crl/proof/).

The transformation (Bancilhon, Maier, Sagiv and Ullman's magic sets, with Beeri and
Ramakrishnan's adornments): a derived predicate `p` asked with bound positions `a` (`bf`: first
bound, second free) becomes `p_bf`, guarded by `magic_p_bf`, the bound values asked for. Each
rule `p(..) :- L1, ..., Ln.` for `p_a` becomes `p_a(..) :- magic_p_a(..), L1', ..., Ln'.`, and
each body atom `Li = q(..)` of a derived `q` gets `magic_q_c(bound args) :- magic_p_a(..),
L1', ..., L(i-1)'.`, where `c` says which of its arguments the head's bound variables and the
literals before it bind (sideways information passing left to right, as written; a comparison
or negated atom joins the prefix as soon as what it needs is bound, as the engine's join order
places it).

Why the kept facts give every proof in full: for an adorned `p_a`, the transformed program derives
exactly the facts of the full model whose bound arguments `magic_p_a` holds (the standard
completeness of magic sets). So for every derivation `p(t) :- q1(s1), ..., qn(sn)` in the full
model of a relevant `p(t)`, by induction on i, `magic_qi_c` holds for `si`'s bound arguments and
`qi(si)` is relevant too: every premise of every derivation of a relevant fact is relevant. The
original program evaluated on relevant facts alone then derives each relevant fact at the
iteration the full model does, so its recorded derivation has the same, least, height.

Scope: a derived predicate the cone negates, and everything it depends on, is evaluated in full
(a negated atom needs the whole closed world); it keeps its name and its rules, and the
transformed program stays stratified (`Magic.full`). A goal without a constant gains nothing, nor
does one whose rules ask for its predicate with nothing bound (`path(X, 0)` on
`path(X, Z) :- path(X, Y), edge(Y, Z).` asks for every `path(X, Y)`): then no transformation is
made, and `Magic.reason` says why.

Limits: at most `MAX_PATTERNS` adorned predicates (beyond, `transform` declines and `crl prove`
evaluates in full), so a hostile program cannot make the transformation exponential.

Invariant: every clause of `Magic.program` is safe (checked with `check_safety` as it is made);
the names it adds (`p_bf`, `magic_p_bf`) are fresh: a name the program uses gets `_` appended.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, replace

from crl.program import arith
from crl.program.clauses import Clause, check_safety
from crl.program.program import Program
from crl.syntax import nodes as n


@dataclass
class Magic:
    """What `transform` made: the program (None when nothing was transformed, and `reason` says why),
    the adorned predicates of each original one, and the derived predicates evaluated in full."""

    program: Program | None
    adorned: dict[str, list[str]] = field(default_factory=dict)   # original pred -> its adorned preds
    full: dict[str, str] = field(default_factory=dict)            # derived pred evaluated in full -> why
    reason: str = ""
    seeds: dict[str, set] = field(default_factory=dict)           # magic pred -> the goals' bound values

    def relevant(self, model) -> dict[str, set]:
        """The relevant facts of each adorned original predicate, read off a model of `program`."""
        out: dict[str, set] = {}
        for pred, names in self.adorned.items():
            rows: set = set()
            for name in names:
                rows.update(model.facts(name))
            out[pred] = rows
        return out

    def describe(self) -> str:
        """How a goal-directed evaluation goes, in one line."""
        if self.program is None:
            return f"full evaluation: {self.reason}"
        if not self.full:
            return "goal-directed"
        return "goal-directed; evaluated in full: " + ", ".join(f"{p} ({why})" for p, why in sorted(self.full.items()))

    def text(self) -> str:
        """The transformed program as crl text (input facts left out), for `crl show magic`."""
        if self.program is None:
            return f"% no transformation: {self.reason}\n"
        lines = [f"% {self.describe()}"]
        for pred, rows in sorted(self.seeds.items()):
            lines.extend(f"{n.format_fact(pred, row)}." for row in sorted(rows, key=repr))
        inputs = sum(len(rows) for pred, rows in self.program.facts.items() if pred not in self.seeds)
        lines.extend(str(clause) for clause in self.program.rules)
        lines.append(f"% {len(self.program.rules)} rules; {inputs} input facts, not shown")
        return "\n".join(lines) + "\n"


def transform(program: Program, goals) -> Magic:
    """The magic-set transformation of the cone of `goals` (atoms) for their binding patterns.

    >>> from crl.program.query import goal_atom
    >>> program = Program.from_text("path(X, Y) :- edge(X, Y). path(X, Z) :- path(X, Y), edge(Y, Z). edge(1, 2).")
    >>> magic = transform(program, [goal_atom("path(1, X)")])
    >>> print(magic.text(), end="")
    % goal-directed
    magic_path_bf(1).
    path_bf(X, Y) :- magic_path_bf(X), edge(X, Y).
    path_bf(X, Z) :- magic_path_bf(X), path_bf(X, Y), edge(Y, Z).
    % 2 rules; 1 input facts, not shown
    """
    derived = program.derived()
    seeds: list[tuple[str, str, tuple]] = []
    for atom in goals:
        if atom.pred not in derived:
            return Magic(None, reason=f"{atom.pred} is an input predicate, nothing to derive")
        pattern, values = "", []
        for term in atom.args:
            if isinstance(term, n.Var):
                pattern += "f"
                continue
            try:
                values.append(arith.evaluate(term, {}))
            except arith.ArithmeticFault as fault:
                return Magic(None, reason=fault.message)
            pattern += "b"
        if "b" not in pattern:
            return Magic(None, reason=f"the goal {atom} has no constant")
        seeds.append((atom.pred, pattern, tuple(sys.intern(v) if isinstance(v, str) else v for v in values)))
    cone = program.strata.cone(atom.pred for atom in goals)
    rules = [clause for clause in program.rules if clause.head.pred in cone]
    full = _full(program, rules, derived)
    for pred, _, _ in seeds:
        if pred in full:
            return Magic(None, reason=f"the goal's predicate {pred} is {full[pred]}")
    try:
        return _Builder(program, rules, derived, full).build(seeds)
    except _TooMany:
        return Magic(None, reason=f"the goal's rules ask for more than {MAX_PATTERNS} binding patterns")
    except _Everything as everything:
        return Magic(None, reason=str(everything))


MAX_PATTERNS = 1000  # adorned predicates; a program whose arguments permute can reach 2**arity of each


class _TooMany(Exception):
    pass


class _Everything(Exception):
    """The goal's predicate is asked for with no argument bound: its whole cone is relevant, and
    the transformation would only add the cost of finding that out."""


def _full(program: Program, rules: list[Clause], derived: set[str]) -> dict[str, str]:
    """The derived predicates evaluated in full: those negated in the cone and all they depend on."""
    full: dict[str, str] = {}
    for clause in rules:
        for lit in clause.body:
            if isinstance(lit, n.Negation) and lit.atom.pred in derived:
                full.setdefault(lit.atom.pred, "negated")
    for pred in list(full):
        for below in program.strata.cone([pred]):
            if below in derived:
                full.setdefault(below, f"below the negated {pred}")
    return full


class _Builder:
    def __init__(self, program: Program, rules: list[Clause], derived: set[str], full: dict[str, str]):
        self.program, self.rules, self.derived, self.full = program, rules, derived, full
        self.taken = set(program.arities)
        self.names: dict[tuple[str, str], tuple[str, str]] = {}   # (pred, pattern) -> (adorned, magic)
        self.out: list[Clause] = []
        self.arities = dict(program.arities)
        self.todo: list[tuple[str, str]] = []
        self.goals: set[str] = set()

    def fresh(self, base: str, arity: int) -> str:
        name = base
        while name in self.taken:
            name += "_"
        self.taken.add(name)
        self.arities[name] = (arity, None)
        return name

    def adorn(self, pred: str, pattern: str) -> tuple[str, str]:
        key = (pred, pattern)
        if key not in self.names:
            if len(self.names) >= MAX_PATTERNS:
                raise _TooMany
            arity = self.program.arities[pred][0]
            suffix = pattern or "0"
            self.names[key] = (self.fresh(f"{pred}_{suffix}", arity),
                               self.fresh(f"magic_{pred}_{suffix}", pattern.count("b")))
            if pattern and "b" not in pattern and pred in self.goals:  # found at once, not after building the rest
                raise _Everything(f"the rules of {pred} ask for every {pred} fact ({self.names[key][0]}): "
                                  "nothing to leave out")
            self.todo.append(key)
        return self.names[key]

    def add(self, head: n.Atom, body: list[n.Literal]) -> None:
        if len(body) == 1 and body[0] == head:
            return  # magic_p_bf(X) :- magic_p_bf(X): says nothing
        clause = Clause(len(self.out), head, tuple(body), None, "")
        check_safety(clause)
        self.out.append(replace(clause, text=str(clause)))

    def build(self, seeds) -> Magic:
        seeded: dict[str, set] = {}
        self.goals = {pred for pred, _, _ in seeds}
        for pred, pattern, values in seeds:
            seeded.setdefault(self.adorn(pred, pattern)[1], set()).add(values)
        facts = {pred: set(rows) for pred, rows in seeded.items()}
        while self.todo:
            pred, pattern = self.todo.pop(0)
            for clause in self.rules:
                if clause.head.pred == pred:
                    self.rule(clause, pattern)
            if self.program.facts.get(pred):  # p's own input facts, kept under its name: p_a(X..) :- magic_p_a(..), p(X..).
                args = tuple(n.Var(f"X{i}") for i in range(len(pattern)))
                adorned, magic = self.names[(pred, pattern)]
                bound = tuple(a for a, p in zip(args, pattern) if p == "b")
                self.add(n.Atom(adorned, args), [n.Atom(magic, bound), n.Atom(pred, args)])
        for clause in self.rules:
            if clause.head.pred in self.full:
                self.out.append(replace(clause, id=len(self.out)))
        used = {lit.pred if isinstance(lit, n.Atom) else lit.atom.pred
                for clause in self.out for lit in clause.body if not isinstance(lit, n.Comparison)}
        produced = {clause.head.pred for clause in self.out}  # a predicate evaluated in full keeps its facts too
        for pred in used | produced:
            if pred in self.program.facts:
                facts[pred] = self.program.facts[pred]
        adorned: dict[str, list[str]] = {}
        for (pred, _), (name, _) in self.names.items():
            adorned.setdefault(pred, []).append(name)
        magic_program = Program(self.out, facts, [], self.arities, source=self.program.source)
        return Magic(magic_program, adorned, dict(self.full), seeds=seeded)

    def rule(self, clause: Clause, pattern: str) -> None:
        """`clause` for its head asked with `pattern`: the guarded rule, and one magic rule per derived body atom."""
        taken = {name for part in (clause.head, *clause.body) for name in n.variables(part)}
        bound: set[str] = set()
        magic_args: list[n.Term] = []
        waiting: list[n.Literal] = []
        for term, mode in zip(clause.head.args, pattern):
            if mode != "b":
                continue
            if isinstance(term, (n.Var, n.Const)):
                magic_args.append(term)
                bound.update(n.variables(term))
            else:  # p(X + 1) asked with a value V: V = X + 1, tested once X is bound
                name = _fresh_var(taken)
                magic_args.append(n.Var(name))
                bound.add(name)
                waiting.append(n.Comparison("=", n.Var(name), term))
        adorned, magic = self.names[(clause.head.pred, pattern)]
        guard = n.Atom(magic, tuple(magic_args))
        prefix: list[n.Literal] = [guard]
        self._place(waiting, bound, prefix, clause)
        for lit in clause.body:
            if not isinstance(lit, n.Atom):
                waiting.append(lit)
                self._place(waiting, bound, prefix, clause)
                continue
            atom = lit
            if atom.pred in self.derived and atom.pred not in self.full:
                mode = "".join("b" if isinstance(a, n.Const) or a.name in bound else "f" for a in atom.args)
                body_adorned, body_magic = self.adorn(atom.pred, mode)
                asked = tuple(a for a, m in zip(atom.args, mode) if m == "b")
                self.add(n.Atom(body_magic, asked), list(prefix))
                atom = n.Atom(body_adorned, atom.args, atom.span)
            prefix.append(atom)
            bound.update(n.variables(atom))
            self._place(waiting, bound, prefix, clause)
        prefix.extend(waiting)  # safety leaves none: every comparison's inputs are bound by now
        head = n.Atom(adorned, clause.head.args, clause.head.span)
        self.add(head, prefix)

    @staticmethod
    def _place(waiting: list[n.Literal], bound: set[str], prefix: list[n.Literal], clause: Clause) -> None:
        """Move each waiting comparison or negated atom whose inputs are bound into the prefix, as the
        engine's join order would (crl/engine/joins.py), binding `X = e`'s X."""
        progress = True
        while progress:
            progress = False
            for lit in list(waiting):
                if isinstance(lit, n.Negation):
                    ready = all(v in bound or v in clause.existential for v in n.variables(lit))
                else:
                    left, right = set(n.variables(lit.left)), set(n.variables(lit.right))
                    ready = left <= bound and right <= bound
                    if not ready and lit.op == "=":
                        for target, source in ((lit.left, right), (lit.right, left)):
                            if isinstance(target, n.Var) and target.name not in bound and source <= bound:
                                bound.add(target.name)
                                ready = True
                                break
                if ready:
                    waiting.remove(lit)
                    prefix.append(lit)
                    progress = True


def _fresh_var(taken: set[str]) -> str:
    i = 0
    while f"V{i}" in taken:
        i += 1
    taken.add(f"V{i}")
    return f"V{i}"
