"""The meaning of crl's builtins: integer arithmetic, bitwise operators and comparisons.

Owns: one definition of every operator, used by constant folding, by the engine's compiled
rules and by proof export. (The checker has its own, written separately on purpose.)

Semantics: integers are arbitrary precision; `/` and `mod` truncate toward zero, as in C,
Soufflé and clingo, so `a == (a / b) * b + a mod b`; shift counts must lie in 0..63;
arithmetic and ordering comparisons need integers, while `=` and `!=` compare any constants.
"""

from __future__ import annotations

import operator

from crl.syntax import nodes as n


MAX_DIGITS = 4300
"""The most digits an integer may have: what a proof can carry (docs/proof-format.md; the checker
keeps its own copy of the number in crl/checker/schema.py, and a test keeps them equal)."""
INT_LIMIT = 10**MAX_DIGITS
MAX_DEPTH = 100
"""The deepest an expression may nest (operators within operators): what a proof can carry."""


def depth(term: n.Term) -> int:
    """How many operators an expression nests, as a proof writes it.

    >>> depth(n.Const(1)), depth(n.Binary("+", n.Binary("*", n.Var("X"), n.Const(2)), n.Negate(n.Var("Y"))))
    (0, 2)
    """
    if isinstance(term, n.Negate):
        return 1 + depth(term.operand)
    if isinstance(term, n.Binary):
        return 1 + max(depth(term.left), depth(term.right))
    return 0


class ArithmeticFault(Exception):
    """An operator applied outside its domain; `code` names the crl error code."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


def _ints(op: str, a, b) -> None:
    if type(a) is not int or type(b) is not int:
        bad = a if type(a) is not int else b
        raise ArithmeticFault("type_error", f"'{op}' needs integers, got the symbol {n.format_value(bad)}")


def div(a, b):
    """Division truncating toward zero.

    >>> div(-7, 2), div(7, -2), div(7, 2)
    (-3, -3, 3)
    """
    _ints("/", a, b)
    if b == 0:
        raise ArithmeticFault("division_by_zero", f"division by zero: {a} / 0")
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def mod(a, b):
    """Remainder with the sign of the dividend (truncating division).

    >>> mod(-7, 2), mod(7, -2), mod(7, 2)
    (-1, 1, 1)
    """
    _ints("mod", a, b)
    if b == 0:
        raise ArithmeticFault("division_by_zero", f"division by zero: {a} mod 0")
    return a - b * div(a, b)


def shl(a, b):
    _ints("bshl", a, b)
    if not 0 <= b <= 63:
        raise ArithmeticFault("arithmetic_error", f"shift count {b} is outside 0..63")
    return a << b


def shr(a, b):
    _ints("bshr", a, b)
    if not 0 <= b <= 63:
        raise ArithmeticFault("arithmetic_error", f"shift count {b} is outside 0..63")
    return a >> b


def _checked(op: str, fn):
    def apply(a, b):
        _ints(op, a, b)
        return fn(a, b)
    return apply


BINARY = {
    "+": _checked("+", operator.add), "-": _checked("-", operator.sub), "*": _checked("*", operator.mul),
    "/": div, "mod": mod, "band": _checked("band", operator.and_), "bor": _checked("bor", operator.or_),
    "bxor": _checked("bxor", operator.xor), "bshl": shl, "bshr": shr,
}


def negate(a):
    if type(a) is not int:
        raise ArithmeticFault("type_error", f"unary '-' needs an integer, got the symbol {n.format_value(a)}")
    return -a


def compare(op: str, a, b) -> bool:
    """Whether `a op b` holds.

    >>> compare("<", 1, 2), compare("=", "a", "a"), compare("!=", 1, "1")
    (True, True, True)
    """
    if op == "=":
        return a == b
    if op == "!=":
        return a != b
    _ints(op, a, b)
    return {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge}[op](a, b)


def evaluate(term: n.Term, subst: dict):
    """The value of a term under a substitution (every variable of the term bound).

    >>> evaluate(n.Binary("+", n.Var("X"), n.Const(1)), {"X": 41})
    42
    """
    if isinstance(term, n.Const):
        return term.value
    if isinstance(term, n.Var):
        return subst[term.name]
    if isinstance(term, n.Negate):
        return negate(evaluate(term.operand, subst))
    # Binary: evaluate iteratively would only matter for absurdly deep expressions; terms are written by hand.
    return BINARY[term.op](evaluate(term.left, subst), evaluate(term.right, subst))
