"""A reader for plain rule files, the shape of the files crl ships: the same nodes as the parser, without lark.

Owns: `parse_plain`, which reads text made only of grid blocks and rules `head :- body.` whose literals are
atoms, `not` atoms and one comparison of arithmetic terms (variables, integers, lowercase
symbols, binary operators, no parentheses), with `%` comments; and which gives up (returns
None) on anything else: facts, strings, parentheses in terms, unary minus, `/`, `?-`,
directives, legends, other comments, reserved words out of place, or any text that does
not follow the grammar. The caller then parses with lark, which also reports every error.
Does not own: errors or the grammar (grammars/crl.lark, crl/syntax/parse.py).

Why: lark takes ~40 ms to parse the 63 lines of the shipped dynamics, paid on every world.

Invariant: when it returns a module, that module equals, node for node and span for span
(texts included), what `parse_text` makes of the same text; tests/test_syntax_plain.py
checks it on every shipped rule file and on generated programs.
"""

from __future__ import annotations

import re
import sys
from itertools import islice

from crl.errors import Source, Span
from crl.syntax import nodes as n

_TOKEN = re.compile(r"(?P<ws>[ \t\f\r\n]+)|(?P<comment>%[^\n]*)|(?P<grid>grid[ \t]*\{[^}]*\})|(?P<var>[A-Z_][A-Za-z0-9_]*)"
                    r"|(?P<name>[a-z][A-Za-z0-9_]*)|(?P<int>[0-9]+)|(?P<punct>:-|!=|<=|>=|[<>=.,()+*-])|(?P<other>.)")
_CMP = frozenset({"=", "!=", "<", "<=", ">", ">="})
# Binary operators and how tight each binds, as in the grammar; all associate to the left.
_BINARY = {op: tight for op, tight in n.PRECEDENCE.items() if op != "/"}  # `/` is not a token here: lark's
_MAX_DIGITS = n.MAX_DIGITS  # a longer literal is lark's to report
# Lark's tree of a long expression is as deep as its operators are many, and transforming a deep
# tree runs out of stack (a parse_error, "nested too deeply"; ~500 operators): longer ones are lark's.
_MAX_OPERATORS = 100


class _GiveUp(Exception):
    pass


def _tokens(text: str):
    """(kind, text, offset, line, column, end line, end column) of each token, columns from 1 (the end's
    exclusive), as lark counts them; `_GiveUp` at a character it does not read. Lazily, so that a
    file of facts is given up at its first fact, not after reading it all."""
    line, line_start = 1, 0
    reserved = n.RESERVED
    for found in _TOKEN.finditer(text):
        kind, value = found.lastgroup, found.group()
        if kind == "ws":
            if "\n" in value:
                line += value.count("\n")
                line_start = found.start() + value.rindex("\n") + 1
            continue
        if kind == "comment":
            continue
        if kind == "other":
            raise _GiveUp
        if kind == "name" and value in reserved:
            kind = "reserved"
        pos = found.start()
        col = pos - line_start + 1
        if kind == "grid" and "\n" in value:  # a map is the one token that may span lines; its end column
            newlines = value.count("\n")      # counts from its last line
            yield kind, value, pos, line, col, line + newlines, len(value) - value.rindex("\n")
            line += newlines
            line_start = pos + value.rindex("\n") + 1
        else:
            yield (kind if kind != "punct" else value, value, pos, line, col, line, col + len(value))


def parse_plain(text: str, source: Source) -> n.Module | None:
    """The module of `text` if it is plain rules, else None (then parse it with `parse_text`).

    >>> from crl.errors import Source
    >>> [str(item) for item in parse_plain("p(X) :- q(X), not r(X), X != a.", Source("p", "")).items]
    ['p(X) :- q(X), not r(X), X != a.']
    >>> parse_plain('p("a").', Source("p", "")) is None
    True
    """
    try:
        items = _Reader(_tokens(text), source, text).items()
    except _GiveUp:
        return None
    return n.Module(source.name, tuple(items))


class _Reader:
    """Recursive descent over the tokens; every node comes with its first and last token."""

    def __init__(self, tokens, source: Source, text: str):
        self.tokens: list[tuple] = []
        self.more = tokens
        self.at = 0
        self.source = source
        self.text = text

    def token(self, ahead: int = 0) -> tuple | None:
        i = self.at + ahead
        tokens = self.tokens
        if i >= len(tokens):  # read on, some tokens at a time
            tokens.extend(islice(self.more, i + 64 - len(tokens)))
            if i >= len(tokens):
                return None
        return tokens[i]

    def peek(self, ahead: int = 0) -> str:
        token = self.token(ahead)
        return token[0] if token is not None else "$END"

    def take(self, kind: str | None = None):
        token = self.token()
        if token is None or (kind is not None and token[0] != kind):
            raise _GiveUp
        self.at += 1
        return token

    def span(self, first, last) -> Span:
        return Span(self.source, first[3], first[4], last[5], last[6])

    def items(self) -> list[n.Rule | n.GridBlock]:
        out = []
        while self.peek() != "$END":
            if self.peek() == "grid":
                token = self.take()
                out.append(n.grid_block(token[1], self.source, token[3], token[4], self.span(token, token)))
                continue
            head, first, _ = self.atom()
            self.take(":-")  # a fact: the parser's, which also lifts plain fact lines
            body = [self.literal()[0]]
            while self.peek() == ",":
                self.take()
                body.append(self.literal()[0])
            last = self.take(".")
            text = self.text[first[2]:last[2] + 1]
            out.append(n.Rule(head, tuple(body), self.span(first, last), text))
        return out

    def atom(self):
        first = self.take("name")
        name = sys.intern(first[1])
        if self.peek() != "(":
            return n.Atom(name, (), self.span(first, first)), first, first
        self.take()
        args = [self.expression()[0]]
        while self.peek() == ",":
            self.take()
            args.append(self.expression()[0])
        last = self.take(")")
        return n.Atom(name, tuple(args), self.span(first, last)), first, last

    def literal(self):
        kind = self.peek()
        if kind == "reserved" and self.token()[1] == "not":
            first = self.take()
            atom, _, last = self.atom()
            return n.Negation(atom, self.span(first, last)), first, last
        if kind == "name" and self.peek(1) in ("(", ",", "."):
            return self.atom()
        left, first, _ = self.expression()
        op = self.take()
        if op[0] not in _CMP:
            raise _GiveUp
        right, _, last = self.expression()
        return n.Comparison(op[1], left, right, self.span(first, last)), first, last

    def expression(self):
        self.operators = 0
        return self.term()

    def term(self, loosest: int = 1):
        left, first, last = self.primary()
        while True:
            token = self.token()
            op = None if token is None else token[1] if token[0] in ("reserved", "+", "-", "*") else None
            tightness = _BINARY.get(op, 0)
            if tightness < loosest:
                return left, first, last
            self.take()
            self.operators += 1
            if self.operators > _MAX_OPERATORS:
                raise _GiveUp
            right, _, last = self.term(tightness + 1)
            left = n.Binary(op, left, right, self.span(first, last))

    def primary(self):
        token = self.take()
        kind, value = token[0], token[1]
        span = self.span(token, token)
        if kind == "var":
            return n.Var(value, span), token, token
        if kind == "name":
            return n.Const(sys.intern(value), span), token, token
        if kind == "int" and len(value) <= _MAX_DIGITS:
            return n.Const(int(value), span), token, token
        raise _GiveUp
