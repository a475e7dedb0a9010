"""Errors every stage of crl raises, and the source spans they point at.

Owns: `Source` (a named text), `Span` (a region of one source), `CrlError` and its
subclasses, each with a stable `code` that tests and tools may match on.
Does not own: deciding what is an error; each stage raises its own.

Invariant: an error's `str()` is the whole message a user sees:
``file:line:col: error[code]: what is wrong``, the offending line with a caret, and a hint
saying what to do. The CLI prints exactly that and exits with the error's `exit_code` (2 for
bad input, 3 for `InternalError`); no traceback reaches a user.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, eq=False)
class Source:
    """A named text: a file's path and contents, or an inline string."""

    name: str
    text: str

    def __repr__(self) -> str:
        return f"Source({self.name!r})"

    def line(self, number: int) -> str:
        """Line `number` as the parser counts lines: ended by "\\n" only, so that a \\r, \\x85 or
        \\u2028 inside a string (which `str.splitlines` would break at) does not shift the rest."""
        lines = self.text.split("\n")
        return lines[number - 1].removesuffix("\r") if 0 < number <= len(lines) else ""


@dataclass(frozen=True)
class Span:
    """A region of a source, 1-based lines and columns; `end` is exclusive."""

    source: Source
    line: int
    col: int
    end_line: int
    end_col: int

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
