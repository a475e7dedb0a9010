"""Text -> syntax tree: the lark LALR parser for grammars/crl.lark, and its Transformer.

Owns: turning one source text into a `Module` of nodes with spans, and turning lark's
exceptions into `ParseError` (file:line:col, the expected tokens in crl spelling, a caret).
Does not own: includes (crl/syntax/include.py) or any check of meaning (crl/program/).

The Transformer is stateless and purely syntactic; its default handler raises, so a grammar
rule without a method fails loudly instead of leaking a lark Tree.
"""

from __future__ import annotations

import gc
import os
import re
import stat
import sys
from functools import cache
from pathlib import Path

from crl.errors import ParseError, Source, Span, span_of
from crl.syntax import nodes as n
from crl.syntax.plain import parse_plain

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    import lark
    from lark import Lark, Token

# lark, hashlib, heapq, tempfile and typing are imported where they are used: a text the plain reader reads (every
# shipped rule file, a world of rules and a map) needs none of them, and they cost ~80 ms a run.


def grammar_text() -> str:
    """The grammar, from the checkout's grammars/ or, installed, from the crl.grammars package data."""
    checkout = Path(__file__).resolve().parents[2] / "grammars" / "crl.lark"
    if checkout.is_file():
        return checkout.read_text(encoding="utf-8")
    from importlib import resources

    return resources.files("crl.grammars").joinpath("crl.lark").read_text(encoding="utf-8")


@cache
def _parser() -> Lark:
    """The LALR parser, built once per process; its tables are cached in the user's cache folder.

    Building the tables takes ~0.1 s, a third of a small run. lark stores them with pickle, so
    loading a cache file is running it: the file is read only from a folder and as a file that
    this user owns and nobody else can write (`_private`), never from a shared temporary folder,
    and it is written whole or not at all (a temporary file in the same folder, then a rename).
    Its name carries a digest of the grammar, the options and the lark and Python versions, so
    a stale cache is never read. Without such a folder crl builds the tables each time.
    """
    import hashlib

    import lark
    from lark import Lark

    text = grammar_text()
    options = dict(parser="lalr", propagate_positions=True, maybe_placeholders=True)
    folder = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "crl"
    key = f"{text}{sorted(options.items())}{lark.__version__}{sys.version_info[:2]}"
    path = folder / f"grammar-{hashlib.sha256(key.encode()).hexdigest()[:16]}.lark"
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        if not _private(folder, directory=True):
            return Lark(text, **options)
        if _private(path, directory=False):
            with open(path, "rb") as stream:
                return Lark.load(stream)
    except Exception:  # an unreadable or damaged cache is rebuilt, never reported
        pass
    parser = Lark(text, **options)
    try:
        import tempfile

        handle, temporary = tempfile.mkstemp(dir=folder, prefix=".grammar-", suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as stream:
                parser.save(stream)
            os.replace(temporary, path)
        finally:
            if os.path.exists(temporary):
                os.unlink(temporary)
    except Exception:  # no cache this time: the next run builds the tables again
        pass
    return parser


def _private(path: Path, *, directory: bool) -> bool:
    """Whether `path` is a real folder (or regular file) owned by this user and writable by no one else."""
    try:
        info = path.lstat()
    except OSError:
        return False
    kind = stat.S_ISDIR(info.st_mode) if directory else stat.S_ISREG(info.st_mode)
    return kind and info.st_uid == os.getuid() and not info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


# How each terminal reads in an error message.
_TERMINAL_NAMES = {
    "NAME": "a lowercase name", "VARIABLE": "a variable", "STRING": "a string", "INT": "an integer",
    "CMP": "a comparison (= != < <= > >=)", "GRID": "a grid block", "LEGEND": "legend",
    "$END": "end of input",
}


def _describe(terminal: str) -> str:
    if terminal in _TERMINAL_NAMES:
        return _TERMINAL_NAMES[terminal]
    for term in _parser().terminals:
        if term.name == terminal and term.pattern.type == "str":
            return f"'{term.pattern.value}'"
    return terminal


def _expected(names) -> str:
    described = sorted({_describe(t) for t in names}, key=lambda d: (not d.startswith("'"), len(d), d))
    if len(described) > 8:
        described = described[:8] + ["..."]
    return ", ".join(described)


MAX_DIGITS = n.MAX_DIGITS
"""The longest integer literal crl reads; Python's conversion is quadratic in the digits."""


def _integer(digits: str, span: Span) -> int:
    if len(digits.lstrip("-")) > MAX_DIGITS:
        raise ParseError(f"an integer literal of {len(digits)} digits is longer than crl reads ({MAX_DIGITS})",
                         span, hint="compute large numbers with arithmetic instead of writing them out")
    return int(digits)


def _unescape(literal: str, span: Span | None = None) -> str:
    """The text of a quoted literal: `\\n \\t \\r \\" \\\\` and `\\u{HEX}` (a code point) are escapes;
    any other `\\c` is `c`."""
    body = literal[1:-1]
    if "\\" not in body:
        return body
    out, i = [], 0
    table = {"n": "\n", "t": "\t", "r": "\r", '"': '"', "\\": "\\"}
    while i < len(body):
        ch = body[i]
        if ch == "\\" and body.startswith("u{", i + 1):
            end = body.find("}", i + 3)
            digits = body[i + 3:end] if end > 0 else ""
            code = int(digits, 16) if 0 < len(digits) <= 6 and all(c in _HEX for c in digits) else -1
            if not (0 <= code <= 0x10FFFF) or 0xD800 <= code <= 0xDFFF:
                raise ParseError(f"bad escape in {literal[:40]}: \\u{{...}} takes the hex code of a character",
                                 span, hint='write e.g. "\\u{1b}" for ESC or "\\u{e9}" for é')
            out.append(chr(code))
            i = end + 1
        elif ch == "\\" and i + 1 < len(body):
            out.append(table.get(body[i + 1], body[i + 1]))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


_HEX = frozenset("0123456789abcdefABCDEF")


@cache
def _to_nodes() -> type:
    """The Transformer class, made when lark is first needed."""
    from lark import Transformer, v_args

    @v_args(meta=True, inline=True)
    class _ToNodes(Transformer):
        """One method per grammar alias; each builds one node with its span."""

        def __init__(self, source: Source, text: str):
            super().__init__()
            self.source = source
            self.text = text  # what lark parsed: the source with plain fact lines blanked, same line numbers

        def __default__(self, data, children, meta):
            raise AssertionError(f"grammar rule {data!r} has no Transformer method")

        def _span(self, meta) -> Span | None:
            if getattr(meta, "empty", True):
                return None
            return Span(self.source, meta.line, meta.column, meta.end_line, meta.end_column)

        def _tok(self, token: Token) -> Span:
            return Span(self.source, token.line, token.column, token.end_line, token.end_column)

        def _text(self, meta) -> str:
            return self.text[meta.start_pos:meta.end_pos]

        def start(self, meta, *items):
            return tuple(items)

        # items
        def rule(self, meta, head, body):
            return n.Rule(head, body, self._span(meta), self._text(meta))

        def fact(self, meta, head):
            return n.Rule(head, (), self._span(meta), self._text(meta))

        def query(self, meta, body):
            return n.QueryItem(body, self._span(meta), self._text(meta))

        def include(self, meta, path):
            return n.Include(_unescape(path, self._tok(path)), self._span(meta))

        def input(self, meta, name, path):
            return n.Input(name.pred, _unescape(path), self._span(meta))

        def grid(self, meta, token):
            return n.grid_block(str(token), self.source, token.line, token.column, self._span(meta))

        def legend(self, meta, _keyword, char, pred):
            return n.Legend(_unescape(char, self._tok(char)), pred.pred, self._span(meta))

        def legend_choice(self, meta, _keyword, char, name, *options):
            if name.pred not in ("one_of", "one_cell"):
                raise ParseError(f"a legend entry with options reads one_of(...) or one_cell(...), not {name.pred}(...)",
                                 name.span, hint='write e.g. legend "?" one_of("#", ".") or legend "s" one_cell("S", ".").')
            return n.LegendChoice(_unescape(char), tuple(_unescape(o) for o in options), self._span(meta),
                                  one_cell=name.pred == "one_cell")

        def one_of(self, meta, _keyword, *alternatives):
            return n.OneOf(tuple(alternatives), self._span(meta))

        def choice_atom(self, meta, name, *args):
            return self.atom(meta, name, *args)

        def alternative(self, meta, *atoms):
            return tuple(n.Rule(atom, (), atom.span, str(atom)) for atom in atoms)

        def body(self, meta, *literals):
            return tuple(literals)

        # literals
        def negation(self, meta, atom):
            return n.Negation(atom, self._span(meta))

        def comparison(self, meta, left, op, right):
            return n.Comparison(str(op), left, right, self._span(meta))

        def atom(self, meta, name, *args):
            args = tuple(a for a in args if a is not None)
            return n.Atom(name.pred, args, self._span(meta))

        def _reject_reserved(self, token: Token) -> None:
            if str(token) in n.RESERVED:
                raise ParseError(f"'{token}' is a reserved word and cannot name a predicate or a symbol",
                                 self._tok(token), hint=f'write "{token}" in double quotes to use it as a symbol')

        def name(self, meta, token):
            # Reuses Atom as a carrier for a predicate name and its span.
            self._reject_reserved(token)
            return n.Atom(sys.intern(str(token)), (), self._tok(token))

        # terms
        def variable(self, meta, token):
            return n.Var(str(token), self._tok(token))

        def symbol(self, meta, token):
            self._reject_reserved(token)
            return n.Const(sys.intern(str(token)), self._tok(token))

        def string(self, meta, token):
            return n.Const(sys.intern(_unescape(str(token), self._tok(token))), self._tok(token))

        def integer(self, meta, token):
            return n.Const(_integer(str(token), self._tok(token)), self._tok(token))

        def neg(self, meta, operand):
            if isinstance(operand, n.Const) and isinstance(operand.value, int):
                return n.Const(-operand.value, self._span(meta))
            return n.Negate(operand, self._span(meta))

        def _binary(op):
            def build(self, meta, left, right):
                return n.Binary(op, left, right, self._span(meta))
            return build

        add, sub, mul, div, mod = _binary("+"), _binary("-"), _binary("*"), _binary("/"), _binary("mod")
        band, bor, bxor, bshl, bshr = _binary("band"), _binary("bor"), _binary("bxor"), _binary("bshl"), _binary("bshr")
        del _binary

    return _ToNodes


@cache
def _fact_patterns() -> tuple[re.Pattern, re.Pattern]:
    """A line holding exactly one ground fact of integers and bare symbols, e.g. `edge(12, b).`, and one
    of its arguments. Compiled when first needed: a text the plain reader reads never needs them."""
    return (re.compile(r"[ \t]*([a-z][A-Za-z0-9_]*)\(([-a-zA-Z0-9_, \t]*)\)[ \t]*\.[ \t\r\f]*(?:%[^\n]*)?\Z"),
            re.compile(r"[ \t]*(?:(-?[0-9]+)|([a-z][A-Za-z0-9_]*))[ \t]*\Z"))


@cache
def _opaque() -> re.Pattern:
    """The grammar's own strings, comments and grid blocks, as one pattern: where a line is not code.

    Scanning for the leftmost of them reads them as the lexer does: a `%` inside a string, a
    `"` inside a comment and either inside a map belong to what started first. A grid block
    starts a token only where no name or variable runs into it.
    """
    terms = {t.name: t.pattern.to_regexp() for t in _parser().terminals}
    parts = [terms["STRING"], terms["COMMENT"], terms["BLOCK_COMMENT"], "(?<![A-Za-z0-9_])" + terms["GRID"]]
    # The lookahead lets the scan skip to a candidate first character (twice as fast on plain lines).
    return re.compile("(?=[\"%/g])(?:" + "|".join(f"(?:{part})" for part in parts) + ")")


def _mask(match: re.Match) -> str:
    # Comments are blanks to the parser; a string or a map is a token that is not '.'. Newlines stay.
    token = match.group()
    fill = " " if token[0] in "%/" else "\x00"
    return fill * len(token) if "\n" not in token else re.sub("[^\n]", fill, token)


def _split_facts(text: str, src: Source) -> tuple[str, list[n.Rule]]:
    """Take lines that are one plain ground fact out of the text, leaving blank lines for lark.

    Why: input facts dominate large programs, and lark spends ~0.1 ms on each; these lines
    mean the same either way. Only lines that start a statement qualify, so a fact-shaped
    continuation of a multi-line rule is left to lark. Whether a line starts one is read from
    the text with strings, comments and grid blocks masked as the lexer reads them, so a
    fact-shaped row of a map, or a line inside a block comment, stays where it is.
    """
    if "(" not in text:
        return text, []
    # The nodes built here hold no cycles, and the cycle collector would walk the growing list
    # of them again and again (a third of the time on 100,000 facts): it waits until the end.
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _lift_facts(text, src)
    finally:
        if collecting:
            gc.enable()


def _lift_facts(text: str, src: Source) -> tuple[str, list[n.Rule]]:
    fact_line, fact_arg = _fact_patterns()
    lines = text.split("\n")
    masked = _opaque().sub(_mask, text) if '"' in text or "%" in text or "/" in text or "grid" in text else text
    code_lines = lines if masked == text else masked.split("\n")
    facts: list[n.Rule] = []
    at_statement_start = True
    intern = sys.intern
    consts: dict[int | str, n.Const] = {}  # constants without a span are shared, as facts repeat them
    for number, line in enumerate(lines, start=1):
        code = code_lines[number - 1]
        match = fact_line.match(line) if at_statement_start else None
        if match is not None and (code == line or fact_line.match(code)):
            pred = match.group(1)
            args = []
            for part in match.group(2).split(",") if match.group(2).strip() else ():
                arg = fact_arg.match(part)
                if arg is None or arg.group(2) in n.RESERVED:
                    args = None
                    break
                value = arg.group(1)
                if value is not None and len(value) > MAX_DIGITS:
                    args = None  # lark reports it, with its position
                    break
                value = int(value) if value is not None else arg.group(2)
                const = consts.get(value)
                if const is None:
                    const = consts[value] = n.Const(intern(value) if type(value) is str else value)
                args.append(const)
            if args is not None and pred not in n.RESERVED:
                start = len(line) - len(line.lstrip(" \t")) + 1
                close = match.end(2) + 1
                end = line.index(".", close) + 2
                span = Span(src, number, start, number, end)
                head = n.Atom(intern(pred), tuple(args), Span(src, number, start, number, close + 1))
                facts.append(n.Rule(head, (), span, line[start - 1:end - 1]))
                lines[number - 1] = ""
                continue
        code = code.strip()
        if code:
            at_statement_start = code.endswith(".")
    return "\n".join(lines), facts


def parse_text(text: str, source: str | Source = "inline") -> n.Module:
    """Parse one source text (includes are not followed here).

    >>> [str(item) for item in parse_text("p(X) :- q(X, _), X != a.").items]
    ['p(X) :- q(X, _), X != a.']
    """
    src = source if isinstance(source, Source) else Source(source, text)
    plain = parse_plain(text, src)  # the same module, when the text is plain rules and maps
    if plain is not None:
        return plain
    import lark

    rest, facts = _split_facts(text, src)
    try:
        tree = _parser().parse(rest)
    except lark.exceptions.UnexpectedInput as exc:
        raise _parse_error(exc, src, rest) from None
    try:
        items = _to_nodes()(src, rest).transform(tree)
    except lark.exceptions.VisitError as exc:
        raise exc.orig_exc from None
    except RecursionError:
        raise ParseError("an expression or rule is nested too deeply to read", Span(src, 1, 1, 1, 2),
                         hint="split it into several rules or equations of a few hundred terms each") from None
    if facts:
        import heapq

        items = list(heapq.merge(facts, items, key=lambda item: (item.span.line, item.span.col)))
    return n.Module(src.name, tuple(items))


_GRID_BLOCK = r"grid[ \t]*\{[^}]*\}"  # compiled (once, by re's cache) when an error needs it


def _brace_in_map_row(text: str, pos: int) -> int | None:
    """The offset of a grid block's closing '}' when it stands after a map row's characters on the line of
    the error at `pos`: the map went on past it, and the error is the rest of that row."""
    line_start = text.rfind("\n", 0, pos) + 1
    for block in re.compile(_GRID_BLOCK).finditer(text, 0, pos):
        brace = block.end() - 1
        if block.start() < line_start <= brace < pos and text[line_start:brace].strip():
            return brace
    return None


def _respan(span: Span, source: Source) -> Span:
    return Span(source, span.line, span.col, span.end_line, span.end_col)


def _parse_error(exc: lark.exceptions.UnexpectedInput, src: Source, text: str) -> ParseError:
    import lark

    # Offsets are into `text`, which has the same lines as the source (plain facts blanked, and
    # never the line of the error): positions are read from it, the excerpt and hint from the source.
    original, src = src, Source(src.name, text) if text != src.text else src
    pos = getattr(exc, "pos_in_stream", None)
    if isinstance(exc, lark.exceptions.UnexpectedToken) and exc.token.type == "$END":
        pos = len(src.text)
    if pos is None:
        pos = len(src.text)
    pos = min(max(pos, 0), len(src.text))
    end = pos + 1
    if isinstance(exc, lark.exceptions.UnexpectedToken) and exc.token.type != "$END":
        found = f"'{exc.token}'"
        end = max(end, exc.token.end_pos or end)
        expected = exc.expected
    elif isinstance(exc, lark.exceptions.UnexpectedCharacters):
        found = f"character {src.text[pos]!r}" if pos < len(src.text) else "end of input"
        expected = exc.allowed or ()
    else:
        found = "end of input"
        expected = getattr(exc, "expected", ()) or ()
    if pos >= len(src.text) and src.text:
        pos = len(src.text.rstrip("\n")) - 1 if src.text.rstrip("\n") else 0
        end = pos + 1
    span = span_of(src, pos, min(end, len(src.text)) if src.text else pos)
    span, src = Span(original, span.line, span.col, span.end_line, span.end_col), original
    brace = _brace_in_map_row(src.text, pos)
    if brace is not None:
        return ParseError("'}' ends a grid block, so it cannot stand in a map row", _respan(span_of(src, brace, brace + 1), original),
                          hint="map rows use '#', '.', letters, digits and legend characters; put '}' on its own "
                               "line after the last row")
    message = f"unexpected {found}"
    if expected:
        message += f"; expected {_expected(expected)}"
    hint = "every rule and fact ends with '.'; arguments are separated by ','"
    if "'.'" in message and span.line > 1 and not src.line(span.line)[:span.col - 1].strip():
        hint = f"is a '.' missing at the end of the statement before line {span.line}?"
    if "%" in src.line(span.line) or "%" in src.line(span.line - 1):
        hint = "'%' starts a comment in crl; use 'mod' for the remainder"
    return ParseError(message, span, hint=hint)
