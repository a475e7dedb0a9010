"""What terms and comparisons mean, and how facts, terms and literals are written in messages.

Owns: `Reject` (a well-formed proof is wrong), the value of a term under a substitution, whether a comparison
holds, and the one-line renderings every message uses. This is written apart from crl's own arithmetic on purpose:
the checker must not share code with the engine it checks.

Semantics (contracts, "The language"): integers are arbitrary precision; `/` and `mod` truncate toward zero, as in
C; shift counts lie in 0..63; arithmetic and ordering comparisons need integers, `=` and `!=` compare any constants.
Any violation raises `Reject`, so a proof that needs it is invalid. Values stay below 10**4300 in magnitude, the
largest integers a proof can carry in JSON.
"""

from __future__ import annotations

import json
import operator
import re

from crl.checker.schema import INT_LIMIT, MAX_DIGITS, Atom, Cmp, Fact, Op, Rule, Var

_SYMBOL = re.compile(r"[a-z][A-Za-z0-9_]*")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class Reject(Exception):
    """The proof is well formed but does not hold; the message names the mismatch."""


def value(term, subst: dict):
    """The value of a term, every variable of which `subst` binds.

    >>> value(Op("/", (Op("neg", (7,)), Var("X"))), {"X": 2}), value(Op("mod", (-7, 2)), {})
    (-3, -1)
    >>> value(Op("+", (Var("X"), 1)), {"X": "a"})
    Traceback (most recent call last):
    crl.checker.terms.Reject: arithmetic on the symbol a in X + 1
    """
    kind = type(term)  # Var and Op have no subclasses
    if kind is Var:
        return subst[term.name]
    if kind is not Op:
        return term
    args = [subst[arg.name] if type(arg) is Var else value(arg, subst) for arg in term.args]
    for arg in args:
        if type(arg) is not int:
            raise Reject(f"arithmetic on the symbol {render_const(arg)} in {render_term(term)}")
    try:
        result = ARITHMETIC[term.op](*args)
    except Reject as err:
        raise Reject(f"{err} in {render_term(term)}") from None
    if not -INT_LIMIT < result < INT_LIMIT:
        raise Reject(f"the value of {render_term(term)} has more than {MAX_DIGITS} digits")
    return result


def variables(part) -> set[str]:
    """The variables of a term, an atom or a comparison.

    >>> sorted(variables(Atom("p", (Var("X"), Op("+", (Var("Y"), 1))))))
    ['X', 'Y']
    """
    if isinstance(part, Var):
        return {part.name}
    if isinstance(part, Cmp):
        return variables(part.left) | variables(part.right)
    if isinstance(part, (Atom, Op)):
        return set().union(*(variables(arg) for arg in part.args))
    return set()


def _divide(a: int, b: int) -> int:
    if b == 0:
        raise Reject("division by zero")
    quotient = abs(a) // abs(b)
    return quotient if (a < 0) == (b < 0) else -quotient


def _shift_count(n: int) -> int:
    if not 0 <= n <= 63:
        raise Reject(f"shift count {n} is outside 0..63")
    return n


ARITHMETIC = {
    "+": operator.add,
    "-": operator.sub,
    "*": operator.mul,
    "/": _divide,
    "mod": lambda a, b: a - b * _divide(a, b),
    "band": operator.and_,
    "bor": operator.or_,
    "bxor": operator.xor,
    "bshl": lambda a, n: a << _shift_count(n),
    "bshr": lambda a, n: a >> _shift_count(n),
    "neg": operator.neg,
}

ORDERINGS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}


def holds(op: str, left, right) -> bool:
    """Whether `left op right` holds; an ordering of anything but two integers is rejected.

    >>> holds("!=", 1, "1"), holds("<=", -2, 3)
    (True, True)
    """
    if op == "=":
        return left == right
    if op == "!=":
        return left != right
    if type(left) is not int or type(right) is not int:
        raise Reject(f"the ordering {render_const(left)} {op} {render_const(right)} needs two integers")
    return ORDERINGS[op](left, right)


def render_const(const) -> str:
    """`a`, `"New York"`, `3`: lowercase identifiers bare, other symbols JSON-quoted."""
    if type(const) is int:
        return str(const)
    return const if _SYMBOL.fullmatch(const) else _quoted(const)


def render_name(name: str) -> str:
    return name if _NAME.fullmatch(name) else _quoted(name)


# JSON quoting escapes C0 controls; these too, so that a message never moves a terminal's cursor
# or reorders what it shows: DEL, C1 controls, line and paragraph separators, bidirectional controls.
_UNSAFE = re.compile("[\x7f-\x9f\u061c\u200e\u200f\u2028-\u202e\u2066-\u2069]")


def _quoted(text: str) -> str:
    return _UNSAFE.sub(lambda m: f"\\u{ord(m.group()):04x}", json.dumps(text, ensure_ascii=False))


def render_atom(pred: str, rendered_args: list) -> str:
    return f"{render_name(pred)}({','.join(rendered_args)})" if rendered_args else render_name(pred)


def render_fact(fact: Fact) -> str:
    """A fact as messages print it.

    >>> render_fact(Fact("edge", ("a", "New York", 3))), render_fact(Fact("ready", ()))
    ('edge(a,"New York",3)', 'ready')
    """
    return render_atom(fact.pred, [render_const(arg) for arg in fact.args])


def render_term(term) -> str:
    """A term as written in crl, parenthesised where it nests.

    >>> render_term(Op("*", (Op("+", (Var("X"), 1)), Op("neg", (Var("Y"),)))))
    '(X + 1) * (-Y)'
    """
    if isinstance(term, Var):
        return render_name(term.name)
    if not isinstance(term, Op):
        return render_const(term)
    operands = [f"({render_term(arg)})" if isinstance(arg, Op) else render_term(arg) for arg in term.args]
    return f"-{operands[0]}" if term.op == "neg" else f"{operands[0]} {term.op} {operands[1]}"


def render_literal(literal: Atom | Cmp) -> str:
    if isinstance(literal, Cmp):
        return f"{render_term(literal.left)} {literal.op} {render_term(literal.right)}"
    atom = render_atom(literal.pred, [render_term(arg) for arg in literal.args])
    return f"not {atom}" if literal.negated else atom


def render_rule(rule: Rule) -> str:
    """A rule as messages print it: rendered from its structure, never from its `text`, which nothing checks.

    >>> X = Var("X")
    >>> render_rule(Rule(0, "anything", Atom("p", (X,)), (Atom("q", (X, 1)), Atom("r", (X,), negated=True))))
    'p(X) :- q(X,1), not r(X).'
    """
    return f"{render_literal(rule.head)} :- {', '.join(render_literal(lit) for lit in rule.body)}."
