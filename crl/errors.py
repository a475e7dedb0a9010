"""Errors every stage of crl raises, and the source spans they point at.

Owns: `Source` (a named text), `Span` (a region of one source), `CrlError` and its
subclasses, each with a stable `code` that tests and tools may match on; and `frozen`, the
frozen dataclass written once that they, the syntax nodes and the program's records are.
Does not own: deciding what is an error; each stage raises its own.

Invariant: an error's `str()` is the whole message a user sees:
``file:line:col: error[code]: what is wrong``, the offending line with a caret, and a hint
saying what to do. The CLI prints exactly that and exits with the error's `exit_code` (2 for
bad input, 3 for `InternalError`); no traceback reaches a user.
"""

from __future__ import annotations

from dataclasses import FrozenInstanceError, dataclass, fields
from operator import attrgetter

class Frozen:
    """What `@dataclass(frozen=True)` gives a class, written once for every frozen class of crl.

    Why: Python 3.11's dataclasses compile six functions for each frozen class at import
    (~1.5 ms a class, and crl has two dozen). A class made with `frozen` still is a dataclass
    (`fields`, `replace` and `__match_args__` work as before) with its own `__init__`, which stores
    its fields in its `__dict__` (what `object.__setattr__` would do, twice as fast); equality,
    hash, repr and the refusal to change a field behave exactly as the frozen dataclass's
    (tests/test_syntax_nodes.py).
    """

    __slots__ = ()
    _compared = _shown = ()  # set by `frozen`: the tuple of an instance's fields that compare; the fields repr shows

    def __eq__(self, other):
        if other.__class__ is self.__class__:
            compared = self._compared
            return compared(self) == compared(other)
        return NotImplemented

    def __hash__(self):
        return hash(self._compared(self))

    def __repr__(self):
        return self.__class__.__qualname__ + f"({', '.join(f'{name}={getattr(self, name)!r}' for name in self._shown)})"

    def __setattr__(self, name, value):
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name):
        raise FrozenInstanceError(f"cannot delete field {name!r}")


def frozen(cls: type) -> type:
    """Make `cls`, a subclass of `Frozen` with its own `__init__`, a frozen dataclass without compiling code.

    A class that defines `__eq__` itself keeps it, and `__hash__` with it (`Source`: equal only to itself).
    """
    cls.__init__.__annotations__["return"] = None  # as a dataclass's: its signature, and so its __doc__, match
    cls = dataclass(init=False, repr=False, eq=False)(cls)
    compared = [f.name for f in fields(cls) if f.compare]
    get = attrgetter(*compared)
    cls._compared = staticmethod((lambda obj: (get(obj),)) if len(compared) == 1 else get)
    cls._shown = tuple(f.name for f in fields(cls) if f.repr)
    return cls


@frozen
class Source(Frozen):
    """A named text: a file's path and contents, or an inline string."""

    name: str
    text: str

    def __init__(self, name: str, text: str):
        own = self.__dict__
        own["name"], own["text"] = name, text

    __eq__ = object.__eq__  # a source is equal only to itself, as an `eq=False` dataclass
    __hash__ = object.__hash__

    def __repr__(self) -> str:
        return f"Source({self.name!r})"

    def line(self, number: int) -> str:
        """Line `number` as the parser counts lines: ended by "\\n" only, so that a \\r, \\x85 or
        \\u2028 inside a string (which `str.splitlines` would break at) does not shift the rest."""
        lines = self.text.split("\n")
        return lines[number - 1].removesuffix("\r") if 0 < number <= len(lines) else ""


@frozen
class Span(Frozen):
    """A region of a source, 1-based lines and columns; `end` is exclusive."""

    source: Source
    line: int
    col: int
    end_line: int
    end_col: int

    def __init__(self, source: Source, line: int, col: int, end_line: int, end_col: int):
        own = self.__dict__
        own["source"] = source
        own["line"] = line
        own["col"] = col
        own["end_line"] = end_line
        own["end_col"] = end_col

    @property
    def file(self) -> str:
        return self.source.name

    def __str__(self) -> str:
        return f"{self.source.name}:{self.line}:{self.col}"

    def excerpt(self, window: int = 100) -> str:
        """The first line of the span with a caret under it; a long line is cut to a window around it."""
        text = self.source.line(self.line)
        if not text:
            return ""
        width = (self.end_col - self.col) if self.end_line == self.line else len(text) - self.col + 1
        width = max(1, min(width, window))
        start = max(0, min(self.col - 1 - window // 2, len(text) - window))
        shown = text[start:start + window]
        left, right = ("..." if start > 0 else ""), ("..." if start + window < len(text) else "")
        before = shown[:self.col - 1 - start]
        pad = " " * len(left) + "".join("\t" if c == "\t" else " " for c in before)
        marker = pad + "^" * min(width, window - (self.col - 1 - start))
        return f"    {left}{shown}{right}\n    {marker}"

    def to_json(self) -> dict:
        return {"file": self.source.name, "line": self.line, "col": self.col}


def span_of(source: Source, start: int, end: int) -> Span:
    """The span of the character offsets [start, end) of `source`."""
    text = source.text
    line = text.count("\n", 0, start) + 1
    col = start - (text.rfind("\n", 0, start) + 1) + 1
    end_line = text.count("\n", 0, end) + 1
    end_col = end - (text.rfind("\n", 0, end) + 1) + 1
    return Span(source, line, col, end_line, end_col)


class CrlError(Exception):
    """Base of every error crl reports to a user. `code` is stable; `span` may be None."""

    code = "error"
    exit_code = 2

    def __init__(self, message: str, span: Span | None = None, *, hint: str = "", code: str | None = None,
                 notes: tuple[tuple[str, Span], ...] = ()):
        super().__init__(message)
        if code is not None:
            self.code = code
        self.message = message
        self.span = span
        self.hint = hint
        self.notes = notes

    def __str__(self) -> str:
        where = f"{self.span}: " if self.span is not None else ""
        parts = [f"{where}error[{self.code}]: {self.message}"]
        if self.span is not None and (excerpt := self.span.excerpt()):
            parts.append(excerpt)
        for text, span in self.notes:
            parts.append(f"{span}: note: {text}")
            if excerpt := span.excerpt():
                parts.append(excerpt)
        if self.hint:
            parts.append(f"hint: {self.hint}")
        return "\n".join(parts)


class ParseError(CrlError):
    code = "parse_error"


class IncludeError(CrlError):
    code = "include_error"


class InputError(CrlError):
    """A fact file that cannot be read as facts: missing, too large, or a bad line (crl/program/inputs.py)."""

    code = "input_error"


class ProgramError(CrlError):
    """A program that parses but is not a valid Datalog program.

    Codes: unbound_variable, arity_mismatch, cyclic_negation.
    """


class EvaluationError(CrlError):
    """A failure while evaluating: type_error, division_by_zero, arithmetic_error."""


class WorldError(CrlError):
    code = "world_error"


class UsageError(CrlError):
    """A request that cannot be served as asked (bad option, bad query text, missing file)."""

    code = "usage_error"


class InternalError(CrlError):
    """A fault in crl itself, reported at the input that met it (e.g. generated code that does not compile)."""

    code = "internal_error"
    exit_code = 3


def plural(number: int, noun: str) -> str:
    """A number and its noun, in the plural unless it is one: the wording of every message crl prints.

    >>> plural(1, "step"), plural(3, "step")
    ('1 step', '3 steps')
    """
    return f"{number} {noun}{'s' * (number != 1)}"
