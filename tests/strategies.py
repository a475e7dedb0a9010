"""Hypothesis strategies for random Datalog programs, as reference data and as .crl text.

Owns: generating programs in tests/reference.py's representation, and rendering them to .crl text in the
many spellings the language allows (bare or quoted symbols, ``p`` or ``p()``, comments, statement order,
body order, line breaks).
Does not own: evaluating them (tests/reference.py) or comparing with the engine (tests/test_differential.py).

Invariants every generated program keeps, so that its model is defined, finite and error-free:
- every predicate column has a type, ``sym`` or ``int``; facts, heads and joins respect it, so arithmetic and
  ordering comparisons only ever see integers; ``=`` relates values of one type, since it may bind
  its left variable, and only ``!=`` compares across types;
- every rule is safe: head, negated and comparison variables are bound by a positive atom or an assignment
  chain (``Y = X + 1``), except existential ones, which occur in one negated atom and nowhere else (``not
  q(X, P, P)``: no q(X, c, c) for any c); ``_`` never occurs in a head;
- negation is stratified by construction: each derived predicate has a level >= 1, input predicates level 0,
  a rule may use positively predicates of level <= its head's and negate only predicates of lower level;
- every integer a rule computes is guarded (``p(X + 1) :- p(X), X < 4.``, ``Y = X * Z, Y >= -4, Y <= 8``),
  divisors are nonzero constants and shift counts constants in 0..63, so the model stays finite;
- every predicate that occurs is defined in the text: input predicates have at least one fact there,
  derived ones at least one rule.
Strategies shrink toward fewer, smaller, simpler programs: every optional feature is off at the minimum.
"""

from __future__ import annotations

import itertools
import re

from hypothesis import strategies as st

from reference import ANON, Anon, Atom, Cmp, Expr, Not, Program, Rule, Var, predicates, variables

SYMBOLS = ("a", "b", "c", "d", "alice", "x_1", "New York", "Alice", "mod", "7", "not", "50% // off", "/*x*/")
INPUT_NAMES = ("edge", "q", "w_2", "src")
DERIVED_NAMES = ("path", "p", "r1", "reach", "isOk")
VARIABLES = ("X", "Y", "Z", "W", "U", "V", "T", "S", "R", "Q", "Abc", "_v", "X1", "Y2", "Zz")
RESERVED = frozenset({"not", "mod", "band", "bor", "bxor", "bshl", "bshr"})
BARE = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
LOW, HIGH = -4, 8
ARITH = ("+", "-", "*", "band", "bor", "bxor", "/", "mod", "bshl", "bshr")
COMMENTS = ("% p(X) :- q(X).", "// a comment, with punctuation: ?- .", "/* block\n   comment */", "%")


def _chance(draw, percent: int) -> bool:
    """True with about `percent`% probability; shrinks to False."""
    return draw(st.integers(0, 99)) >= 100 - percent


def _few(draw) -> int:
    """0 (60%), 1 (30%) or 2 (10%)."""
    return (0, 0, 0, 0, 0, 0, 1, 1, 1, 2)[draw(st.integers(0, 9))]


def _pick(draw, items):
    return draw(st.sampled_from(list(items)))


class _Scope:
    """The variables of the rule being built: name -> column type, and the names still free."""

    def __init__(self, names):
        self.types: dict[str, str] = {}
        self.free = list(names)

    def fresh(self, kind: str) -> Var:
        name = self.free.pop(0)
        self.types[name] = kind
        return Var(name)

    def of(self, kind: str) -> list[Var]:
        return [Var(n) for n, k in self.types.items() if k == kind]


class _Domain:
    def __init__(self, symbols, ints):
        self.symbols, self.ints = symbols, ints

    def const(self, draw, kind: str):
        if kind == "sym":
            return _pick(draw, self.symbols)
        return _pick(draw, self.ints)


def _body_arg(draw, kind, scope: _Scope, domain: _Domain, here: set[str]):
    """An argument of a positive atom in a column of type `kind`; `here` are the variables already in
    this atom. Mostly a join variable from an earlier atom or a fresh one, so that rules fire."""
    roll = draw(st.integers(0, 19))
    joins = [v for v in scope.of(kind) if v.name not in here]
    if roll <= 9 and joins:
        return _pick(draw, joins)
    if roll <= 15:
        var = scope.fresh(kind)
        here.add(var.name)
        return var
    repeated = [v for v in scope.of(kind) if v.name in here]
    if roll == 16 and repeated:
        return _pick(draw, repeated)
    if roll <= 17:
        return domain.const(draw, kind)
    return ANON


def _expr(draw, ints: list[Var], depth: int):
    """An integer expression over bound integer variables; divisors and shift counts are constants."""
    if depth == 0 or not _chance(draw, 60):
        if ints and not _chance(draw, 20):
            return _pick(draw, ints)
        return draw(st.integers(-3, 6))
    if _chance(draw, 10):
        return Expr("neg", (_expr(draw, ints, depth - 1),))
    op = _pick(draw, ARITH)
    left = _expr(draw, ints, depth - 1)
    if op in ("/", "mod"):
        right = _pick(draw, (2, -2, 3, 1, -1, -3))
    elif op in ("bshl", "bshr"):
        right = _pick(draw, (1, 2, 0, 3, 63))
    else:
        right = _expr(draw, ints, depth - 1)
    return Expr(op, (left, right))


def _guarded(draw, ints: list[Var]):
    """(expression, guards) whose every value is bounded, as ``X + 1`` with ``X < 4``."""
    x = _pick(draw, ints)
    shape = draw(st.integers(0, 2))
    if shape == 0:
        c = draw(st.integers(1, 2))
        return Expr("+", (x, c)), [Cmp(_pick(draw, ("<", "<=")), x, draw(st.integers(0, 5)))]
    if shape == 1:
        c = draw(st.integers(1, 2))
        return Expr("-", (x, c)), [Cmp(_pick(draw, (">", ">=")), x, draw(st.integers(-3, 2)))]
    e = _expr(draw, ints, 2)
    guards = []
    for name in sorted(variables(e)):
        guards += [Cmp(">=", Var(name), LOW), Cmp("<=", Var(name), HIGH)]
    return e, guards


def _assignment(draw, scope: _Scope, domain: _Domain) -> list[Cmp]:
    """``Y = e`` for a fresh Y, with guards bounding Y when e computes something new."""
    ints = scope.of("int")
    if ints and _chance(draw, 70):
        e, _ = _guarded(draw, ints)
        y = scope.fresh("int")
        if not isinstance(e, Expr):
            guards = []
        elif e.op == "+" and _is_simple(e):
            guards = [Cmp("<=", y, draw(st.integers(0, 6)))]
        elif e.op == "-" and _is_simple(e):
            guards = [Cmp(">=", y, draw(st.integers(-3, 2)))]
        else:
            guards = [Cmp(">=", y, LOW), Cmp("<=", y, HIGH)]
        return [Cmp("=", y, e)] + guards
    if scope.types and _chance(draw, 70):
        source = _pick(draw, [Var(n) for n in scope.types])
        kind = scope.types[source.name]
    else:
        kind = _pick(draw, ("sym", "int"))
        source = domain.const(draw, kind)
    return [Cmp("=", scope.fresh(kind), source)]


def _is_simple(e: Expr) -> bool:
    """``X + c`` or ``X - c`` with a positive constant c."""
    return isinstance(e.args[0], Var) and isinstance(e.args[1], int) and e.args[1] > 0


def _comparison(draw, scope: _Scope, domain: _Domain) -> Cmp:
    ints = scope.of("int")
    if ints and _chance(draw, 60):
        left = _pick(draw, ints) if _chance(draw, 80) else _expr(draw, ints, 1)
        others = [v for v in ints if v != left]
        right = _pick(draw, others) if others and _chance(draw, 40) else draw(st.integers(-3, 6))
        return Cmp(_pick(draw, ("<", "<=", ">", ">=")), left, right)
    # `=` may bind its left variable when the engine meets it first, so it only ever relates values of one
    # type: an integer variable never receives a symbol. `!=` only tests, and may compare across types.
    op = "=" if _chance(draw, 30) else "!="
    left = Var(_pick(draw, list(scope.types)))
    kind = scope.types[left.name] if op == "=" else _pick(draw, ("sym", "int"))
    others = [n for n, k in scope.types.items() if n != left.name and (op == "!=" or k == kind)]
    if others and _chance(draw, 50):
        right = Var(_pick(draw, others))
    else:
        right = domain.const(draw, kind)
    return Cmp(op, left, right)


def _negated(draw, pred, sig, scope: _Scope, domain: _Domain) -> Not:
    args: list = []
    existential: list[Var] = []  # named variables of this atom only; taken from `free`, so no other literal uses them
    for kind in sig[pred]:
        same = scope.of(kind)
        roll = draw(st.integers(0, 7))
        if roll <= 2 and same:
            args.append(_pick(draw, same))
        elif roll <= 3:
            args.append(domain.const(draw, kind))
        elif roll == 5 and existential:
            args.append(_pick(draw, existential))  # repeated: the positions must hold equal values
        elif 4 <= roll <= 5 and scope.free:
            existential.append(Var(scope.free.pop(0)))
            args.append(existential[-1])
        else:
            args.append(ANON)
    return Not(Atom(pred, tuple(args)))


def _head_arg(draw, kind, scope: _Scope, domain: _Domain, guards: list):
    same = scope.of(kind)
    roll = draw(st.integers(0, 9))
    if same and roll <= 5:
        return _pick(draw, same)
    if kind == "int" and same and roll <= 8:
        e, g = _guarded(draw, same)
        guards += g
        return e
    return domain.const(draw, kind)


def _recursive_shape(draw, head: str, sig, preds, scope: _Scope):
    """(atoms, head atom) of a classic recursive rule for head, or None if no predicate fits:
    ``h(X, Z) :- h(X, Y), r(Y, Z).``, ``h(X, Z) :- r(X, Y), h(Y, Z).``, ``h(X, Z) :- h(X, Y), h(Y, Z).``,
    ``h(Y) :- h(X), r(X, Y).``"""
    kinds = sig[head]
    shapes = []
    if len(kinds) == 2:
        t1, t2 = kinds
        shapes += [("right", r) for r in preds if sig[r] == (t2, t2)]
        shapes += [("left", r) for r in preds if sig[r] == (t1, t1)]
        if t1 == t2:
            shapes.append(("nonlinear", head))
    elif len(kinds) == 1:
        shapes += [("unary", r) for r in preds if sig[r] == (kinds[0], kinds[0])]
    if not shapes:
        return None
    shape, r = _pick(draw, shapes)
    if shape == "unary":
        x, y = scope.fresh(kinds[0]), scope.fresh(kinds[0])
        return [Atom(head, (x,)), Atom(r, (x, y))], Atom(head, (y,))
    x, z = scope.fresh(kinds[0]), scope.fresh(kinds[1])
    y = scope.fresh(kinds[0] if shape == "left" else kinds[1])
    if shape == "left":
        return [Atom(r, (x, y)), Atom(head, (y, z))], Atom(head, (x, z))
    return [Atom(head, (x, y)), Atom(r, (y, z))], Atom(head, (x, z))


def _copy_shape(draw, head: str, sig, preds, scope: _Scope):
    """(atoms, head atom) of a base rule copying a predicate of the same column types, as
    ``path(X, Y) :- edge(X, Y).``, or None if there is none."""
    same = [r for r in preds if sig[r] == sig[head] and sig[r]]
    if not same:
        return None
    args = tuple(scope.fresh(k) for k in sig[head])
    return [Atom(_pick(draw, same), args)], Atom(head, args)


@st.composite
def _rule(draw, head: str, sig, first, rest, negatable, domain: _Domain, template: str | None = None) -> Rule:
    """A rule for head: its first positive atom over `first`, the others over `rest`, negated atoms over
    `negatable`. With template "copy" or "recursive" its atoms follow that classic shape when one fits."""
    scope = _Scope(draw(st.permutations(VARIABLES)))
    if template == "copy":
        shape = _copy_shape(draw, head, sig, first, scope)
    elif template == "recursive":
        shape = _recursive_shape(draw, head, sig, rest, scope)
    else:
        shape = None
    if shape is not None:
        atoms, head_atom = shape
    else:
        atoms, head_atom = [], None
        for i in range(draw(st.integers(1, 3))):
            pred = _pick(draw, first if i == 0 else rest)
            here: set[str] = set()
            atoms.append(Atom(pred, tuple(_body_arg(draw, k, scope, domain, here) for k in sig[pred])))
    extra: list = []
    for _ in range(_few(draw)):
        extra += _assignment(draw, scope, domain)
    for _ in range(_few(draw) if scope.types else 0):
        extra.append(_comparison(draw, scope, domain))
    for _ in range(_few(draw) if negatable else 0):
        extra.append(_negated(draw, _pick(draw, negatable), sig, scope, domain))
    guards: list = []
    if head_atom is None:
        head_atom = Atom(head, tuple(_head_arg(draw, k, scope, domain, guards) for k in sig[head]))
    body = atoms + extra + guards
    if _chance(draw, 50):
        body = draw(st.permutations(body))
    return Rule(head_atom, tuple(body))


@st.composite
def _program(draw, negation: bool) -> Program:
    domain = _Domain(draw(st.lists(st.sampled_from(SYMBOLS), min_size=3, max_size=6, unique=True)),
                     draw(st.lists(st.integers(-3, 6), min_size=2, max_size=5, unique=True)))
    sig: dict[str, tuple] = {}
    level: dict[str, int] = {}

    graph = _chance(draw, 50)

    def declare(base: str, lvl: int, graph: bool) -> str:
        """A predicate; a graph one is binary over symbols, like edge and path, so that recursion goes deep."""
        arity = 2 if graph else _pick(draw, (1, 2, 0, 3, 2, 1))
        name = base.capitalize() if arity and _chance(draw, 10) else base
        sig[name] = ("sym", "sym") if graph else tuple(_pick(draw, ("sym", "int", "sym")) for _ in range(arity))
        level[name] = lvl
        return name

    inputs = [declare(INPUT_NAMES[i], 0, graph and i == 0) for i in range(draw(st.integers(1, 4)))]
    n_derived = draw(st.integers(1, 5))
    derived = [declare(DERIVED_NAMES[i], draw(st.integers(1, min(3, n_derived))), graph and i == 0)
               for i in range(n_derived)]

    def facts_of(pred: str, min_size: int):
        if not sig[pred]:
            return [(pred, ())] if min_size or _chance(draw, 50) else []
        rows = list(itertools.product(*(domain.symbols if k == "sym" else domain.ints for k in sig[pred])))
        size = min(draw(st.integers(min_size, 10)), len(rows))
        chosen = draw(st.lists(st.integers(0, len(rows) - 1), min_size=size, max_size=size, unique=True))
        return [(pred, rows[i]) for i in chosen]

    facts = [f for p in inputs for f in facts_of(p, 1)]
    for p in derived:
        if _chance(draw, 15):
            facts += facts_of(p, 0)[:3]
    rules = []
    for head in derived:
        below = [p for p in sig if level[p] < level[head]]
        upto = [p for p in sig if level[p] <= level[head]]
        same = [p for p in upto if level[p] == level[head]]
        negatable = below if negation else []
        core = graph and head == derived[0]
        copy = "copy" if core or _chance(draw, 40) else None
        rules.append(draw(_rule(head, sig, below, upto, negatable, domain, copy)))
        for i in range(draw(st.integers(1 if core else 0, 2))):
            recursive = "recursive" if (core and i == 0) or _chance(draw, 40) else None
            first = same if _chance(draw, 70) else upto
            rules.append(draw(_rule(head, sig, first, upto, negatable, domain, recursive)))
    return Program(facts=tuple(facts), rules=tuple(rules))


def symbol_text(s: str, quote: bool = False) -> str:
    """A symbol as .crl text: bare when it can be, quoted when asked or when it must be.

    >>> symbol_text("a"), symbol_text("a", quote=True), symbol_text("New York"), symbol_text("mod")
    ('a', '"a"', '"New York"', '"mod"')
    """
    if quote or not BARE.match(s) or s in RESERVED:
        return '"' + s + '"'
    return s


def _never(kind: str) -> bool:
    return False


def term_text(t, choose=_never, top: bool = True) -> str:
    """A term as .crl text; nested operations and negative constants inside one are parenthesized.

    >>> term_text(Expr("+", (Var("X"), Expr("*", (-2, Var("Y"))))))
    'X + ((-2) * Y)'
    """
    if isinstance(t, Var):
        return t.name
    if isinstance(t, Anon):
        return "_"
    if isinstance(t, str):
        return symbol_text(t, choose("quote"))
    if isinstance(t, int):
        return str(t) if top or t >= 0 else f"({t})"
    if t.op == "neg":
        inner = t.args[0]
        text = "-" + (inner.name if isinstance(inner, Var) else f"({term_text(inner, choose)})")
    else:
        a, b = (term_text(x, choose, top=False) for x in t.args)
        text = f"{a} {t.op} {b}"
    return text if top else f"({text})"


def atom_text(atom: Atom, choose=_never) -> str:
    """``p(a, X)``; a 0-ary atom is ``p`` or, when chosen, ``p()``."""
    if not atom.args:
        return atom.pred + ("()" if choose("parens") else "")
    return f"{atom.pred}({', '.join(term_text(t, choose) for t in atom.args)})"


def literal_text(lit, choose=_never) -> str:
    if isinstance(lit, Atom):
        return atom_text(lit, choose)
    if isinstance(lit, Not):
        return "not " + atom_text(lit.atom, choose)
    text = f"{term_text(lit.left, choose)} {lit.op} {term_text(lit.right, choose)}"
    return f"({text})" if choose("parens") else text


def statement_text(statement, choose=_never) -> str:
    """A fact ``(pred, args)`` or a Rule as one .crl statement."""
    if isinstance(statement, Rule):
        sep = ",\n    " if choose("newline") else ", "
        body = sep.join(literal_text(lit, choose) for lit in statement.body)
        return f"{atom_text(statement.head, choose)} :- {body}."
    pred, args = statement
    return atom_text(Atom(pred, tuple(args)), choose) + "."


def to_text(program: Program) -> str:
    """The canonical rendering: facts, then rules, one statement per line, symbols bare where possible.

    >>> print(to_text(Program(facts=(("e", ("a", "New York")), ("ready", ())),
    ...                       rules=(Rule(Atom("p", (Var("X"),)), (Atom("e", (Var("X"), ANON)),)),))), end="")
    e(a, "New York").
    ready.
    p(X) :- e(X, _).
    """
    return "".join(statement_text(s) + "\n" for s in program.facts + program.rules)


@st.composite
def texts(draw, program: Program) -> str:
    """The program as .crl text in a randomly drawn spelling; every spelling means the same program."""
    rates = {"quote": 30, "parens": 30, "newline": 20}

    def choose(kind: str) -> bool:
        return _chance(draw, rates[kind])

    statements = list(program.facts + program.rules)
    if _chance(draw, 50):
        statements = draw(st.permutations(statements))
    lines = []
    for s in statements:
        if _chance(draw, 10):
            lines.append(_pick(draw, COMMENTS))
        line = statement_text(s, choose)
        if _chance(draw, 10):
            line = _compact(line)
        if _chance(draw, 5):
            line += " " + _pick(draw, COMMENTS[:2])
        lines.append(line)
    separator = "\n\n" if _chance(draw, 10) else "\n"
    return separator.join(lines) + "\n"


def _compact(line: str) -> str:
    """The statement with the optional spaces outside quoted symbols removed: ``p(X,Y):-q(X),r(Y).``"""
    parts = line.split('"')
    for i in range(0, len(parts), 2):
        parts[i] = re.sub(r"\s*(:-|,|\(|\))\s*", r"\1", parts[i])
    return '"'.join(parts)


@st.composite
def programs(draw, negation: bool = True):
    """(program, text) pairs: a random stratified program and one spelling of it."""
    program = draw(_program(negation))
    return program, draw(texts(program))


def positive_programs():
    """(program, text) pairs without negation, for comparing T_P stages with proof heights."""
    return programs(negation=False)


@st.composite
def programs_with_added_facts(draw, negation: bool = True):
    """(program, text, added): text holds the rules and some of the facts, `added` the rest as
    ``[(pred, [tuple, ...]), ...]`` calls to make on ``program.add_facts``; together they are `program`.
    Each predicate keeps at least one fact in the text; some facts are given both ways."""
    program = draw(_program(negation))
    in_text, added = [], []
    seen: set[str] = set()
    for pred, args in program.facts:
        where = draw(st.integers(0, 2)) if pred in seen else 0
        seen.add(pred)
        if where != 1:
            in_text.append((pred, args))
        if where != 0:
            added.append((pred, args))
    calls: list[tuple[str, list]] = []
    for pred, args in added:
        if calls and calls[-1][0] == pred and _chance(draw, 70):
            calls[-1][1].append(args)
        else:
            calls.append((pred, [args]))
    text = draw(texts(Program(facts=tuple(in_text), rules=program.rules)))
    return program, text, calls


@st.composite
def queries(draw, program: Program, model: dict[str, set]):
    """(text, Atom): a query on one of the program's predicates with constants and (possibly repeated)
    variables; constants come from the model's own tuples, so that answers are usually not empty."""
    arity = predicates(program)
    pred = _pick(draw, sorted(arity))
    rows = sorted(model.get(pred, ()), key=repr)
    row = _pick(draw, rows) if rows and _chance(draw, 80) else None
    args = []
    for i in range(arity[pred]):
        if _chance(draw, 50):
            args.append(Var(_pick(draw, ("X", "Y", "Z"))))
        elif row is not None and _chance(draw, 80):
            args.append(row[i])
        else:
            args.append(_pick(draw, ("a", "b", 0, 1, "New York")))
    atom = Atom(pred, tuple(args))
    return atom_text(atom, lambda kind: _chance(draw, 30)), atom
