"""A deliberately naive Datalog evaluator: the oracle the engine is tested against.

Owns: a tiny program representation (frozen dataclasses, constants are plain ``int`` and ``str``), the
simplest stratification there is (raise stratum numbers until they stop moving), naive bottom-up evaluation
(every rule against every combination of facts, every round, until a round adds nothing) and the T_P stage at
which each fact of a positive program first appears.
Does not own: .crl text. It imports nothing from crl, so one misreading of the language cannot hide in both;
tests/strategies.py renders programs to text.

Invariant: nothing here is clever. No indexes, no deltas, no join planning: if the engine and this module
disagree, the reason is found by reading a few dozen lines.

>>> e = lambda x, y: ("edge", (x, y))
>>> X, Y, Z = Var("X"), Var("Y"), Var("Z")
>>> prog = Program(facts=(e("a", "b"), e("b", "c")), rules=(
...     Rule(Atom("path", (X, Y)), (Atom("edge", (X, Y)),)),
...     Rule(Atom("path", (X, Z)), (Atom("path", (X, Y)), Atom("edge", (Y, Z)))),
... ))
>>> sorted(evaluate(prog)["path"])
[('a', 'b'), ('a', 'c'), ('b', 'c')]
>>> stages(prog)[("path", ("a", "c"))]
2
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Var:
    """A named variable (``X``, ``_v``)."""

    name: str


@dataclass(frozen=True)
class Anon:
    """``_``: a fresh variable at each occurrence; existential inside a negated atom."""


ANON = Anon()


@dataclass(frozen=True)
class Expr:
    """An arithmetic term: a binary op of BINARY applied to two terms, or ``neg`` of one."""

    op: str
    args: tuple


@dataclass(frozen=True)
class Atom:
    """``pred(args)``. In a body its args are constants, Var or ANON; a head may also hold Expr."""

    pred: str
    args: tuple = ()


@dataclass(frozen=True)
class Not:
    """``not atom``."""

    atom: Atom


@dataclass(frozen=True)
class Cmp:
    """``left op right`` with op in ``= != < <= > >=``. ``V = e`` with V unbound binds V (an assignment)."""

    op: str
    left: object
    right: object


@dataclass(frozen=True)
class Rule:
    head: Atom
    body: tuple


@dataclass(frozen=True)
class Program:
    """Input facts as ``(pred, args_tuple)`` pairs, and rules."""

    facts: tuple = ()
    rules: tuple = ()


class RefError(Exception):
    """Anything the reference refuses or fails on."""


class ArithmeticFault(RefError):
    """type error, division by zero, shift count out of 0..63."""


class UnsafeRule(RefError):
    pass


class CyclicNegation(RefError):
    pass


class ArityMismatch(RefError):
    pass


class TooLarge(RefError):
    """The evaluation spent more match steps than the caller allowed."""


def trunc_div(a: int, b: int) -> int:
    """Division truncating toward zero, as in C.

    >>> trunc_div(-7, 2), trunc_div(7, -2), trunc_div(-7, -2)
    (-3, -3, 3)
    """
    if b == 0:
        raise ArithmeticFault("division by zero")
    q = abs(a) // abs(b)
    return q if (a < 0) == (b < 0) else -q


def trunc_mod(a: int, b: int) -> int:
    """The remainder of trunc_div: its sign is the dividend's.

    >>> trunc_mod(-7, 2), trunc_mod(7, -2), trunc_mod(-7, -2)
    (-1, 1, -1)
    """
    return a - b * trunc_div(a, b)


def _shift_count(b: int) -> int:
    if not 0 <= b <= 63:
        raise ArithmeticFault(f"shift count {b} is not in 0..63")
    return b


BINARY = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "/": trunc_div,
    "mod": trunc_mod,
    "band": lambda a, b: a & b,
    "bor": lambda a, b: a | b,
    "bxor": lambda a, b: a ^ b,
    "bshl": lambda a, b: a << _shift_count(b),
    "bshr": lambda a, b: a >> _shift_count(b),
}
COMPARISONS = ("=", "!=", "<", "<=", ">", ">=")


def is_const(term) -> bool:
    return type(term) in (int, str)


def same(a, b) -> bool:
    """Constant equality: ``3`` and ``"3"`` differ, and no bool ever equals an int."""
    return type(a) is type(b) and a == b


def variables(term) -> set[str]:
    """The named variables of a term."""
    if isinstance(term, Var):
        return {term.name}
    if isinstance(term, Expr):
        return set().union(*(variables(a) for a in term.args))
    return set()


def value(term, subst: dict):
    """The constant a term denotes under subst; every variable of it must be bound."""
    if isinstance(term, Var):
        return subst[term.name]
    if isinstance(term, Expr):
        vals = [value(a, subst) for a in term.args]
        for v in vals:
            if type(v) is not int:
                raise ArithmeticFault(f"{term.op} applied to non-integer {v!r}")
        if term.op == "neg":
            return -vals[0]
        return BINARY[term.op](*vals)
    if is_const(term):
        return term
    raise RefError(f"no value for {term!r}")


def compare(op: str, a, b) -> bool:
    if op == "=":
        return same(a, b)
    if op == "!=":
        return not same(a, b)
    if type(a) is not int or type(b) is not int:
        raise ArithmeticFault(f"{a!r} {op} {b!r} needs two integers")
    return {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[op]


def predicates(program: Program) -> dict[str, int]:
    """Every predicate of the program and its arity; ArityMismatch if one is used with two."""
    arity: dict[str, int] = {}

    def see(pred, n):
        if arity.setdefault(pred, n) != n:
            raise ArityMismatch(f"{pred} used with arity {arity[pred]} and {n}")

    for pred, args in program.facts:
        see(pred, len(args))
    for rule in program.rules:
        see(rule.head.pred, len(rule.head.args))
        for lit in rule.body:
            if isinstance(lit, Atom):
                see(lit.pred, len(lit.args))
            elif isinstance(lit, Not):
                see(lit.atom.pred, len(lit.atom.args))
    return arity


def existential(rule: Rule) -> set[str]:
    """The variables of a rule that occur in negated atoms and nowhere else."""
    negated = set().union(*(variables(t) for lit in rule.body if isinstance(lit, Not) for t in lit.atom.args))
    elsewhere = set().union(*(variables(t) for t in rule.head.args))
    for lit in rule.body:
        if isinstance(lit, Atom):
            elsewhere |= set().union(*(variables(t) for t in lit.args))
        elif isinstance(lit, Cmp):
            elsewhere |= variables(lit.left) | variables(lit.right)
    return negated - elsewhere


def check_safe(rule: Rule) -> None:
    """Every head, negated and comparison variable is bound by a positive atom or an assignment chain, except
    a variable of one negated atom that occurs nowhere else: it is existential there ("for no P")."""
    bound: set[str] = set()
    for lit in rule.body:
        if isinstance(lit, Atom):
            for t in lit.args:
                if not (is_const(t) or isinstance(t, (Var, Anon))):
                    raise RefError(f"body atom argument {t!r} is not a constant or variable")
                bound |= variables(t)
    assignments = [c for c in rule.body if isinstance(c, Cmp) and c.op == "="]
    grew = True
    while grew:
        grew = False
        for c in assignments:
            for target, source in ((c.left, c.right), (c.right, c.left)):
                if isinstance(target, Var) and target.name not in bound and variables(source) <= bound:
                    bound.add(target.name)
                    grew = True
    needed = set().union(*(variables(t) for t in rule.head.args))
    for lit in rule.body:
        if isinstance(lit, Cmp):
            needed |= variables(lit.left) | variables(lit.right)
        elif isinstance(lit, Not):
            needed |= set().union(*(variables(t) for t in lit.atom.args))
    if any(isinstance(t, Anon) for t in rule.head.args):
        raise UnsafeRule(f"anonymous variable in the head of {rule}")
    for name in existential(rule):
        if sum(name in set().union(*map(variables, lit.atom.args)) for lit in rule.body if isinstance(lit, Not)) > 1:
            raise UnsafeRule(f"{name} occurs only in negated atoms, in more than one, in {rule}")
        needed.discard(name)
    if needed - bound:
        raise UnsafeRule(f"unbound {sorted(needed - bound)} in {rule}")


def stratify(program: Program) -> dict[str, int]:
    """Stratum of every predicate: raise each head to its body's strata (+1 under `not`) until stable."""
    preds = predicates(program)
    stratum = dict.fromkeys(preds, 0)
    changed = True
    while changed:
        changed = False
        for rule in program.rules:
            head = rule.head.pred
            for lit in rule.body:
                if isinstance(lit, Atom):
                    need = stratum[lit.pred]
                elif isinstance(lit, Not):
                    need = stratum[lit.atom.pred] + 1
                else:
                    continue
                if need > stratum[head]:
                    stratum[head] = need
                    changed = True
                    if need > len(preds):
                        raise CyclicNegation(f"{head} depends negatively on itself")
    return stratum


@dataclass
class _Budget:
    limit: int | None
    spent: int = field(default=0)

    def spend(self) -> None:
        self.spent += 1
        if self.limit is not None and self.spent > self.limit:
            raise TooLarge(f"more than {self.limit} match steps")


def match(atom: Atom, fact: tuple, subst: dict) -> dict | None:
    """subst extended so that atom equals fact, or None. ANON matches anything and binds nothing."""
    if len(atom.args) != len(fact):
        return None
    out = dict(subst)
    for term, c in zip(atom.args, fact):
        if isinstance(term, Anon):
            continue
        if isinstance(term, Var):
            if term.name in out:
                if not same(out[term.name], c):
                    return None
            else:
                out[term.name] = c
        elif not same(term, c):
            return None
    return out


def _solve(cmps: list[Cmp], subst: dict) -> dict | None:
    """Run assignments and comparisons in whatever order their variables allow; None if one fails."""
    subst = dict(subst)
    pending = list(cmps)
    while pending:
        for c in pending:
            lb, rb = variables(c.left) <= subst.keys(), variables(c.right) <= subst.keys()
            if lb and rb:
                if not compare(c.op, value(c.left, subst), value(c.right, subst)):
                    return None
            elif c.op == "=" and rb and isinstance(c.left, Var):
                subst[c.left.name] = value(c.right, subst)
            elif c.op == "=" and lb and isinstance(c.right, Var):
                subst[c.right.name] = value(c.left, subst)
            else:
                continue
            pending.remove(c)
            break
        else:
            raise UnsafeRule(f"cannot bind the variables of {pending}")
    return subst


def _absent(atom: Atom, subst: dict, facts: set) -> bool:
    """No fact matches atom under subst; a variable subst leaves unbound (an existential one) matches any
    value, the same value at each of its occurrences."""
    for fact in facts:
        local = dict(subst)
        for t, c in zip(atom.args, fact):
            if isinstance(t, Var) and t.name not in local:
                local[t.name] = c
            elif not (isinstance(t, Anon) or same(value(t, local), c)):
                break
        else:
            return False
    return True


def _consequences(rule: Rule, db: dict[str, set], budget: _Budget):
    """Every head fact of rule over db: all combinations of facts for the positive atoms, then the rest."""
    atoms = [lit for lit in rule.body if isinstance(lit, Atom)]
    cmps = [lit for lit in rule.body if isinstance(lit, Cmp)]
    negs = [lit.atom for lit in rule.body if isinstance(lit, Not)]

    def substs(i: int, subst: dict):
        if i == len(atoms):
            yield subst
            return
        for fact in db[atoms[i].pred]:
            budget.spend()
            extended = match(atoms[i], fact, subst)
            if extended is not None:
                yield from substs(i + 1, extended)

    for subst in substs(0, {}):
        full = _solve(cmps, subst)
        if full is None:
            continue
        if all(_absent(a, full, db[a.pred]) for a in negs):
            yield rule.head.pred, tuple(value(t, full) for t in rule.head.args)


def _rounds(rules, db: dict[str, set], budget: _Budget) -> list[set]:
    """Apply all rules to db, add what is new, repeat until nothing is; the new facts of each round."""
    rounds = []
    while True:
        new = {f for rule in rules for f in _consequences(rule, db, budget) if f[1] not in db[f[0]]}
        if not new:
            return rounds
        for pred, args in new:
            db[pred].add(args)
        rounds.append(new)


def _prepare(program: Program) -> dict[str, set]:
    arity = predicates(program)
    for rule in program.rules:
        check_safe(rule)
    db = {pred: set() for pred in arity}
    for pred, args in program.facts:
        for c in args:
            if not is_const(c):
                raise RefError(f"fact argument {c!r} is not a constant")
        db[pred].add(tuple(args))
    return db


def evaluate(program: Program, max_steps: int | None = None) -> dict[str, set[tuple]]:
    """The perfect model: every predicate of the program (input ones included) -> its set of tuples."""
    db = _prepare(program)
    stratum = stratify(program)
    budget = _Budget(max_steps)
    for level in sorted(set(stratum.values())):
        _rounds([r for r in program.rules if stratum[r.head.pred] == level], db, budget)
    return db


def stages(program: Program, max_steps: int | None = None) -> dict[tuple[str, tuple], int]:
    """For a positive program, (pred, args) -> i, the first T_P iteration that yields it (input facts: 0)."""
    if any(isinstance(lit, Not) for rule in program.rules for lit in rule.body):
        raise RefError("stages are defined for positive programs only")
    db = _prepare(program)
    stage = {(pred, args): 0 for pred, facts in db.items() for args in facts}
    for i, new in enumerate(_rounds(program.rules, db, _Budget(max_steps)), start=1):
        stage.update(dict.fromkeys(new, i))
    return stage


def answers(model: dict[str, set], query: Atom) -> list[dict]:
    """The distinct bindings of the query's named variables over model, as dicts, in sorted order."""
    found = set()
    for fact in model.get(query.pred, ()):
        subst = match(query, fact, {})
        if subst is not None:
            found.add(tuple(sorted(subst.items())))
    return [dict(items) for items in sorted(found, key=repr)]
