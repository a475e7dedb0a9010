"""The syntax tree of a .crl file: one frozen dataclass per construct, each with its span.

Owns: the shape of parsed programs, and how each node prints itself as crl text.
Does not own: meaning. Safety, arity, includes and strata are passes over these nodes
(crl/syntax/include.py, crl/program/).

Constants are Python values: `int` for integers, `str` for symbols (interned), so that
`a` and `"a"` are one symbol. Terms, atoms and literals are shared with crl/program,
which lowers rules but keeps these node types.
"""

from __future__ import annotations

import re
from dataclasses import field

from crl.errors import Frozen, Source, Span, frozen

Value = int | str

_BARE_SYMBOL = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
RESERVED = frozenset({"not", "mod", "band", "bor", "bxor", "bshl", "bshr"})


def format_value(value: Value) -> str:
    """A constant as crl text: bare when it is a plain lowercase identifier, else quoted.

    >>> format_value("a"), format_value("New York"), format_value(-3)
    ('a', '"New York"', '-3')
    >>> print(format_value('tab\\there, "quoted", \\x1b[2J'))
    "tab\\there, \\"quoted\\", \\u{1b}[2J"
    """
    if isinstance(value, int):
        return str(value)
    if _BARE_SYMBOL.match(value) and value not in RESERVED:
        return value
    return '"' + re.sub(_ESCAPED, _escape, value) + '"'


# Characters written as escapes, so that printing a symbol never moves a terminal's cursor or
# reorders what it shows: control characters (C0, DEL, C1), line and paragraph separators,
# and bidirectional controls. `\u{HEX}` reads back as the same character.
# (Compiled when first used, by re's cache: most runs print no symbol that needs quoting.)
_ESCAPED = '[\\\\"\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028-\u202e\u2066-\u2069]'
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\n": "\\n", "\t": "\\t", "\r": "\\r"}


def _escape(match: re.Match) -> str:
    ch = match.group()
    return _ESCAPES.get(ch) or f"\\u{{{ord(ch):x}}}"


def formatter():
    """A fast `format_value` for printing many facts: symbols are formatted once each."""
    cache: dict[str, str] = {}

    def fmt(value: Value) -> str:
        if type(value) is int:
            return str(value)
        text = cache.get(value)
        if text is None:
            text = cache[value] = format_value(value)
        return text
    return fmt


def format_fact(pred: str, args: tuple) -> str:
    """A ground atom as crl text, without spaces: `path(a,"New York")`; 0-ary as `ready`."""
    if not args:
        return pred
    return f"{pred}({','.join(format_value(a) for a in args)})"


_node, _Node = frozen, Frozen  # each node is a frozen dataclass written once (crl/errors.py); its `__init__`
# stores the fields in its `__dict__`, twice as fast as `object.__setattr__` (a parse makes a node a token)


@_node
class Var(_Node):
    """A variable, `X`; each `_` is a variable of its own once lowered (crl/program/clauses.py)."""

    name: str
    span: Span | None = field(default=None, compare=False)

    def __init__(self, name: str, span: Span | None = None):
        own = self.__dict__
        own["name"] = name
        own["span"] = span

    def __str__(self) -> str:
        return self.name


@_node
class Const(_Node):
    """A constant: an `int`, or a `str` symbol (interned), whether written bare or quoted."""

    value: Value
    span: Span | None = field(default=None, compare=False)

    def __init__(self, value: Value, span: Span | None = None):
        own = self.__dict__
        own["value"] = value
        own["span"] = span

    def __str__(self) -> str:
        return format_value(self.value)


# Binary operators in crl spelling, and how tight each binds (higher binds tighter).
MAX_DIGITS = 4000
"""The most digits an integer literal may have (crl/syntax/parse.py and crl/syntax/plain.py refuse longer ones)."""

PRECEDENCE = {"bor": 1, "bxor": 2, "band": 3, "bshl": 4, "bshr": 4, "+": 5, "-": 5, "*": 6, "/": 6, "mod": 6}


@_node
class Binary(_Node):
    """`left op right`, `op` an operator of `PRECEDENCE`."""

    op: str
    left: Term
    right: Term
    span: Span | None = field(default=None, compare=False)

    def __init__(self, op: str, left: Term, right: Term, span: Span | None = None):
        own = self.__dict__
        own["op"] = op
        own["left"] = left
        own["right"] = right
        own["span"] = span

    def __str__(self) -> str:
        mine = PRECEDENCE[self.op]

        def side(term: Term, right: bool) -> str:
            inner = PRECEDENCE.get(term.op, 9) if isinstance(term, Binary) else 9
            text = str(term)
            return f"({text})" if inner < mine or (right and inner == mine) else text

        return f"{side(self.left, False)} {self.op} {side(self.right, True)}"


@_node
class Negate(_Node):
    """`-operand`, unary minus."""

    operand: Term
    span: Span | None = field(default=None, compare=False)

    def __init__(self, operand: Term, span: Span | None = None):
        own = self.__dict__
        own["operand"] = operand
        own["span"] = span

    def __str__(self) -> str:
        inner = str(self.operand)
        return f"-({inner})" if isinstance(self.operand, Binary) else f"-{inner}"


Term = Var | Const | Binary | Negate


@_node
class Atom(_Node):
    """`pred(args)`, a predicate applied to terms; a 0-ary atom has no arguments."""

    pred: str
    args: tuple[Term, ...]
    span: Span | None = field(default=None, compare=False)

    def __init__(self, pred: str, args: tuple[Term, ...], span: Span | None = None):
        own = self.__dict__
        own["pred"] = pred
        own["args"] = args
        own["span"] = span

    @property
    def arity(self) -> int:
        return len(self.args)

    def __str__(self) -> str:
        if not self.args:
            return self.pred
        return f"{self.pred}({', '.join(str(a) for a in self.args)})"


@_node
class Negation(_Node):
    """`not atom`."""

    atom: Atom
    span: Span | None = field(default=None, compare=False)

    def __init__(self, atom: Atom, span: Span | None = None):
        own = self.__dict__
        own["atom"] = atom
        own["span"] = span

    def __str__(self) -> str:
        return f"not {self.atom}"


@_node
class Comparison(_Node):
    """`left op right`, `op` one of `=`, `!=`, `<`, `<=`, `>`, `>=`."""

    op: str
    left: Term
    right: Term
    span: Span | None = field(default=None, compare=False)

    def __init__(self, op: str, left: Term, right: Term, span: Span | None = None):
        own = self.__dict__
        own["op"] = op
        own["left"] = left
        own["right"] = right
        own["span"] = span

    def __str__(self) -> str:
        return f"{self.left} {self.op} {self.right}"


Literal = Atom | Negation | Comparison


@_node
class Rule(_Node):
    """`head :- body.`; a fact is a rule with an empty body. `text` is the rule as written."""

    head: Atom
    body: tuple[Literal, ...]
    span: Span | None = field(default=None, compare=False)
    text: str = field(default="", compare=False)

    def __init__(self, head: Atom, body: tuple[Literal, ...], span: Span | None = None, text: str = ""):
        own = self.__dict__
        own["head"] = head
        own["body"] = body
        own["span"] = span
        own["text"] = text

    def __str__(self) -> str:
        if not self.body:
            return f"{self.head}."
        return f"{self.head} :- {', '.join(str(lit) for lit in self.body)}."


@_node
class QueryItem(_Node):
    """A `?-` query as written; crl/program/query.py makes it a `Query`."""

    body: tuple[Literal, ...]
    span: Span | None = field(default=None, compare=False)
    text: str = field(default="", compare=False)

    def __init__(self, body: tuple[Literal, ...], span: Span | None = None, text: str = ""):
        own = self.__dict__
        own["body"] = body
        own["span"] = span
        own["text"] = text

    def __str__(self) -> str:
        return f"?- {', '.join(str(lit) for lit in self.body)}."


@_node
class Include(_Node):
    """`#include "path"`: the items of another file, which crl/syntax/include.py reads."""

    path: str
    span: Span | None = field(default=None, compare=False)

    def __init__(self, path: str, span: Span | None = None):
        own = self.__dict__
        own["path"] = path
        own["span"] = span


@_node
class Input(_Node):
    """`#input edge "edge.tsv"`: the facts of `pred` are the rows of a file (crl/program/inputs.py).
    `path` is as written, relative to the file holding the directive."""

    pred: str
    path: str
    span: Span | None = field(default=None, compare=False)

    def __init__(self, pred: str, path: str, span: Span | None = None):
        own = self.__dict__
        own["pred"] = pred
        own["path"] = path
        own["span"] = span

    def __str__(self) -> str:
        quoted = format_value(self.path)
        if not quoted.startswith('"'):
            quoted = f'"{quoted}"'
        return f"#input {self.pred} {quoted}"


@_node
class GridBlock(_Node):
    """A map between `grid {` and `}`; `origin` is the span of the map's first character."""

    text: str
    origin: Span
    span: Span | None = field(default=None, compare=False)

    def __init__(self, text: str, origin: Span, span: Span | None = None):
        own = self.__dict__
        own["text"] = text
        own["origin"] = origin
        own["span"] = span


def grid_block(token: str, source: Source, line: int, col: int, span: Span | None) -> GridBlock:
    """The block of a `grid { ... }` token that starts at `line`:`col` of `source`.

    >>> grid_block("grid {\\n#S.G#\\n}", Source("w.crl", ""), 2, 1, None).origin
    Span(source=Source('w.crl'), line=3, col=1, end_line=3, end_col=2)
    """
    brace = token.index("{")
    inner = token[brace + 1:-1]
    # The map starts on the line after `grid {` when nothing but blanks follows the brace.
    head, newline, rest = inner.partition("\n")
    if head.strip() or not newline:
        map_text, line, col = inner, line, col + brace + 1
    else:
        map_text, line, col = rest, line + token[:brace].count("\n") + 1, 1
    return GridBlock(map_text, Span(source, line, col, line, col + 1), span)


@_node
class Legend(_Node):
    """`legend "~" lava.`: map character `char` marks floor cells that also yield `pred(X, Y)`."""

    char: str
    pred: str
    span: Span | None = field(default=None, compare=False)

    def __init__(self, char: str, pred: str, span: Span | None = None):
        own = self.__dict__
        own["char"] = char
        own["pred"] = pred
        own["span"] = span


@_node
class LegendChoice(_Node):
    """`legend "?" one_of("#", ".").`: each `char` cell of the map is, in a possible world, one of `options`.
    `legend "s" one_cell("S", ".").` (`one_cell`): exactly one `char` cell is the first option, the others the second."""

    char: str
    options: tuple[str, ...]
    span: Span | None = field(default=None, compare=False)
    one_cell: bool = False

    def __init__(self, char: str, options: tuple[str, ...], span: Span | None = None, one_cell: bool = False):
        own = self.__dict__
        own["char"] = char
        own["options"] = options
        own["span"] = span
        own["one_cell"] = one_cell

    def __str__(self) -> str:
        return f"legend {_quoted(self.char)} {'one_cell' if self.one_cell else 'one_of'}({', '.join(map(_quoted, self.options))})."


@_node
class OneOf(_Node):
    """`one_of { p(1); q(2), r(3) }`: in each possible world exactly one alternative's facts hold."""

    alternatives: tuple[tuple[Rule, ...], ...]
    span: Span | None = field(default=None, compare=False)

    def __init__(self, alternatives: tuple[tuple[Rule, ...], ...], span: Span | None = None):
        own = self.__dict__
        own["alternatives"] = alternatives
        own["span"] = span

    def __str__(self) -> str:
        return "one_of { " + "; ".join(", ".join(str(fact.head) for fact in alt) for alt in self.alternatives) + " }"


def _quoted(char: str) -> str:
    return '"' + re.sub(_ESCAPED, _escape, char) + '"'


Item = Rule | QueryItem | Include | Input | GridBlock | Legend | LegendChoice | OneOf


@_node
class Module(_Node):
    """One parsed source: its items in order."""

    source_name: str
    items: tuple[Item, ...]

    def __init__(self, source_name: str, items: tuple[Item, ...]):
        own = self.__dict__
        own["source_name"] = source_name
        own["items"] = items


def variables(term_or_literal) -> list[str]:
    """Names of the variables in a term, atom or literal, in order of first occurrence, with repeats."""
    out: list[str] = []
    stack = [term_or_literal]
    while stack:
        node = stack.pop()
        if isinstance(node, Var):
            out.append(node.name)
        elif isinstance(node, Binary):
            stack.append(node.right)
            stack.append(node.left)
        elif isinstance(node, Negate):
            stack.append(node.operand)
        elif isinstance(node, Atom):
            stack.extend(reversed(node.args))
        elif isinstance(node, Negation):
            stack.append(node.atom)
        elif isinstance(node, Comparison):
            stack.append(node.right)
            stack.append(node.left)
    return out
