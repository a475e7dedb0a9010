"""Facts from files: the rows of `#input` directives and of `--facts DIR`, read without the grammar.

Owns: reading one TSV, CSV or Parquet file into a set of rows of one arity, with errors at
file:line:col; finding PRED.tsv / PRED.csv / PRED.parquet in a folder (`folder_inputs`).
Does not own: what a value may be (`program.value_problem`, reused here) or the arity a
program gives a predicate (`program.build` passes it in).

How a file reads (docs/language.md, "Facts from files"): one fact a line, fields separated
by a tab (.tsv, .facts) or a comma (.csv); empty lines are skipped; a field of the form
`-?[0-9]+` is an integer, any other field a symbol, verbatim. A symbol that looks like an
integer is quoted: in TSV as a crl string (`"12"`, escapes `\\t \\n \\" \\\\`), in CSV as RFC 4180
(`"12"`, a quote inside doubled). Parquet columns are typed: integer columns give integers,
string columns symbols.

Invariant: nothing is kept per fact but its tuple: no syntax node, no span. A file of integers
only is parsed as JSON arrays, a block of lines at a time, without a string per field and without a
copy of the whole file (`_all_integers`); any other file is read whole, column by column: a column of plain integers is converted by one `map(int, ...)`, and each
distinct symbol is interned once. Errors are always found by the column reader, at file:line:col.
The rows come back as one frozen `Rows`, which the engine takes as an input relation uncopied.
"""

from __future__ import annotations

import io
import json
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from itertools import chain, repeat
from pathlib import Path

from crl import collector
from crl.errors import InputError, ProgramError, Source, Span
from crl.program.arith import INT_LIMIT, MAX_DIGITS
from crl.syntax import nodes as n

TYPE_CHECKING = False  # typing stays out of start-up (crl/syntax/parse.py)
if TYPE_CHECKING:
    from typing import BinaryIO

MAX_FILE_BYTES = 1 << 30
"""The largest fact file crl reads (1 GiB, about 80 million short facts): a file that is not all integers is read whole."""

CHUNK_BYTES = 1 << 20
"""A file of integers is checked and parsed this many bytes at a time (to the end of a line): a copy of
the whole file, or a list of all its integers, would raise the peak memory by a fifth (5 million facts)."""

MAX_VALUE_CHARS = 10_000
"""The longest field, in characters; an integer is further limited to 4300 digits (docs/proof-format.md)."""

FORMATS = {".tsv": "tsv", ".facts": "tsv", ".csv": "csv", ".parquet": "parquet"}

_INTEGER = re.compile(r"-?[0-9]+\Z")
_NOT_DIGITS = re.compile(r"[^-0-9]")
_CRL_STRING = re.compile(r'"(?:[^"\\\n]|\\.)*"\Z')
_CSV_FIELD = re.compile(r'"((?:[^"]|"")*)"(?=,|\Z)|([^,"]*)(?=,|\Z)')
_PREDICATE = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
# For bytes.translate: every byte but the separator and the newline, deleted (UTF-8 never encodes
# another character with the bytes of tab, comma or newline).
_TO_COMMAS = {sep: bytes.maketrans(b"\n" + sep.encode(), b",,") for sep in ("\t", ",")}
_NOT_SEPARATORS = {sep: bytes(b for b in range(256) if b not in (ord(sep), ord("\n"))) for sep in ("\t", ",")}


class Rows(frozenset):
    """The rows a fact file gave: a frozenset of tuples that also reads as the engine's dict from each
    tuple to its provenance, None for an input fact (crl/engine/relation.py), so the engine's relation of an
    input-only predicate is this set itself, not a dict copied from it (5 million facts: 1.4 s and 52
    bytes a fact). Frozen, so that sharing it is safe: the program's facts and the model's relation
    cannot drift apart; whatever writes facts (`Program.add_facts`, incremental maintenance) first takes
    a copy of its own.

    >>> rows = Rows({("a", 1)})
    >>> rows == {("a", 1)}, rows[("a", 1)], rows.get(("b", 2), "absent"), list(rows.items())
    (True, None, 'absent', [(('a', 1), None)])
    """

    __slots__ = ()

    def __getitem__(self, row):
        if row in self:
            return None
        raise KeyError(row)

    def get(self, row, default=None):
        return None if row in self else default

    def keys(self):
        return self

    def values(self):
        return repeat(None, len(self))

    def items(self):
        return zip(self, repeat(None))


class _Bad(Exception):
    """A field that is not a value: the field as written, and what is wrong with it."""

    def __init__(self, field: str, message: str, hint: str = ""):
        super().__init__(message)
        self.field, self.message, self.hint = field, message, hint


def read_facts(path: Path, shown: str, arity: int | None, *, pred: str, span: Span | None = None,
               where: Span | None = None) -> Rows:
    """The rows of the fact file `path` (named `shown` in errors, as the user wrote it) for `pred`.

    `arity` is the program's arity of `pred` (None: the file's first line decides); `span` is the
    directive that named the file, `where` where the program fixed the arity.

    >>> import tempfile, pathlib
    >>> file = pathlib.Path(tempfile.mkdtemp()) / "edge.tsv"
    >>> _ = file.write_text('a\\t1\\n"12"\\tNew York\\n')
    >>> sorted(read_facts(file, "edge.tsv", 2, pred="edge"), key=str)
    [('12', 'New York'), ('a', 1)]
    """
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise InputError(f"cannot tell the format of {shown}: its name ends in neither "
                         f"{', '.join(FORMATS)}", span, hint="rename the file, e.g. edge.tsv for tab-separated facts")
    with _opened(path, shown, span) as file:
        if arity == 0:
            raise ProgramError(f"{pred} has no arguments, and a fact file holds facts of one or more", span,
                               code="arity_mismatch", hint=f"write the fact `{pred}.` in the program instead")
        # Millions of tuples: the cyclic collector would walk them again and again; in the crl command
        # they are then frozen out of its sight (crl/collector.py, `keep`).
        with collector.paused(keep=True):
            return _decode(file, kind, path, shown, arity, pred, span, where)


def _decode(file: BinaryIO, kind: str, path: Path, shown: str, arity: int | None, pred: str, span: Span | None,
            where: Span | None) -> Rows:
    if kind == "parquet":
        return _parquet(path, shown, arity, pred, span)
    if not file.seekable():  # a pipe (e.g. a FIFO): read once, within the limit a file's size is held to
        data = file.read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:
            raise InputError(f"{shown} has more than the {MAX_FILE_BYTES:,} bytes a fact file may", span,
                             hint="split it into several files, or keep the data in a database")
        file = io.BytesIO(data)
        del data
    rows = _all_integers(file, "\t" if kind == "tsv" else ",", arity)
    if rows is not None:
        return rows
    file.seek(0)
    data = file.read()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        source = Source(shown, data[:exc.start].decode("utf-8", "replace"))
        raise InputError(f"{shown} is not UTF-8 text (byte {exc.start})", Span(source, line, col, line, col + 1),
                         hint="save the file as UTF-8") from None
    del data
    return _text(text.removeprefix("\ufeff"), shown, arity, pred, where, "\t" if kind == "tsv" else ",")


def _all_integers(file: BinaryIO, sep: str, arity: int | None) -> Rows | None:
    """The rows of a file holding integers only, every line with the same number of fields; None for
    any other file, which the careful reader then reads (and finds the line that is wrong, if any).

    The file is read twice, CHUNK_BYTES at a time, to the end of a line (`_blocks`), so that neither a
    copy of the whole file nor a list of all its integers is ever alive beside the rows. First every
    block's bytes are checked at C speed (without its digits and minus signs, what is left must be
    `arity - 1` separators and a newline, line after line), so that a file with a symbol anywhere is
    declined before any row is made; then each block is parsed as one JSON array: JSON's integers,
    `-?(0|[1-9][0-9]*)`, are the fields of crl's integer form `-?[0-9]+` without leading zeros, of the
    same value, and JSON refuses an empty field, `-`, `1-2` or `007`, which go to the careful reader.
    No string is made per field. The digit limit is Python's own limit on converting text to int, set
    to MAX_DIGITS while the arrays are parsed.
    """
    fields, counts = arity, []
    for block in _blocks(file):
        if fields is None:
            first = block.find(b"\n")
            fields = (block if first < 0 else block[:first]).count(sep.encode()) + 1
        lines = _shape(block, sep, fields)
        if lines is None:
            return None
        counts.append(lines)
    if not counts:  # an empty file
        return None
    file.seek(0)
    limit = sys.get_int_max_str_digits()
    sys.set_int_max_str_digits(MAX_DIGITS)
    try:
        return Rows(chain.from_iterable(map(_block_rows, _blocks(file), counts, repeat(sep), repeat(fields))))
    except _NotPlain:
        return None
    finally:
        sys.set_int_max_str_digits(limit)


class _NotPlain(Exception):
    """A block of the integer reader's second pass that JSON refuses (e.g. `007`): the careful reader reads the file."""


def _blocks(file: BinaryIO) -> Iterator[bytes]:
    """The file's bytes from its start, about CHUNK_BYTES at a time, each block ending at the end of a
    line (the last one at the end of the file), without a byte-order mark and with CRLF as LF: the
    blocks, joined, are the file the careful reader reads. A CRLF never spans two blocks; no block is empty."""
    first, pieces = True, []
    while piece := file.read(CHUNK_BYTES):
        cut = piece.rfind(b"\n") + 1
        if not cut:  # a line longer than a chunk: kept in pieces, joined once
            pieces.append(piece)
            continue
        pieces.append(piece[:cut])
        if block := _clean(b"".join(pieces), first):
            yield block
        first, pieces = False, [piece[cut:]]
    if block := _clean(b"".join(pieces), first):
        yield block


def _clean(block: bytes, first: bool) -> bytes:
    if first:
        block = block.removeprefix(b"\xef\xbb\xbf")
    if b"\r" in block:
        block = block.replace(b"\r\n", b"\n").removesuffix(b"\r")  # only the file's last block can end in \r
    return block


def _shape(block: bytes, sep: str, fields: int) -> int | None:
    """The number of lines of `block` if each holds `fields` fields of digits and minus signs only, else None."""
    if block == b"\n":
        return None
    ends = block.endswith(b"\n")
    # What is left without the digits and minus signs must be the separators and newlines of lines of
    # `fields` fields: any other byte (a lone \r, a quote, a letter, a space) is left too, and fails this.
    marks = block.translate(None, b"0123456789-")
    line = sep.encode() * (fields - 1) + b"\n"
    lines = marks.count(b"\n") + (not ends)
    if len(marks) + (not ends) != len(line) * lines or marks != (line * lines)[:len(marks)]:
        return None  # a line with another number of fields
    return lines


def _block_rows(block: bytes, lines: int, sep: str, fields: int) -> Iterator[tuple]:
    """The rows of one block of `lines` lines that passed `_shape`, or _NotPlain."""
    if _shape(block, sep, fields) != lines:  # the file changed since the first pass: JSON could read `1.5`
        raise _NotPlain
    ends = block.endswith(b"\n")
    # Each newline becomes a comma as each separator does; after a final newline a 0 closes the array, dropped below.
    try:
        values = json.loads(b"".join((b"[", block.translate(_TO_COMMAS[sep]), b"0]" if ends else b"]")))
    except ValueError:  # JSONDecodeError, or an integer of more than MAX_DIGITS digits
        raise _NotPlain from None
    if ends:
        values.pop()
    if len(values) != fields * lines:  # each line has `fields` non-empty fields, unless the file changed meanwhile
        raise _NotPlain
    return zip(*[iter(values)] * fields)


@contextmanager
def _opened(path: Path, shown: str, span: Span | None) -> Iterator[BinaryIO]:
    """The fact file, open for reading; a read that fails inside is an InputError too."""
    try:
        if path.is_dir():
            raise InputError(f"{shown} is a directory, not a fact file", span)
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            raise InputError(f"{shown} has {size:,} bytes, more than a fact file may ({MAX_FILE_BYTES:,})", span,
                             hint="split it into several files, or keep the data in a database")
        file = path.open("rb", buffering=0)
    except FileNotFoundError:
        raise InputError(f"no such fact file: {shown}", span, hint="check the path; an #input path is relative "
                         "to the file holding the directive" if span else "check the path") from None
    except OSError as exc:
        raise InputError(f"cannot read {shown}: {exc.strerror}", span) from None
    with file:
        try:
            yield file
        except OSError as exc:
            raise InputError(f"cannot read {shown}: {exc.strerror}", span) from None


def _text(text: str, shown: str, arity: int | None, pred: str, where: Span | None, sep: str) -> Rows:
    if "\r" in text:
        text = text.replace("\r\n", "\n").removesuffix("\r")
    source = Source(shown, text)
    body = text.removesuffix("\n")
    end = body.find("\n")
    guess = arity if arity is not None else (body if end < 0 else body[:end]).count(sep) + 1
    irregular = not (body and not (sep == "," and '"' in text) and _regular(body, sep, guess))
    if not irregular:
        arity = guess
    else:  # blank lines, quoted CSV fields or a line of the wrong arity: line by line
        lines = [line for line in body.split("\n") if line]
        if not lines:
            return Rows()
        if sep == "," and '"' in text:
            return _quoted_csv(lines, source, arity, pred, where)
        arity = lines[0].count(sep) + 1 if arity is None else arity
        if set(map(str.count, lines, repeat(sep))) != {arity - 1}:
            _locate_arity(source, arity, pred, where, sep)
    # Every line has `arity` fields, so the fields of the whole file, in order, are the rows' values
    # one after another. Intermediate lists are dropped as soon as they are used: they, not the
    # rows, set the peak memory of a large file.
    fields = (sep.join(lines) if irregular else body.replace("\n", sep)).split(sep)
    del body
    if irregular:
        del lines
    columns = [fields[j::arity] for j in range(arity)]
    del fields
    try:
        for j in range(arity):
            columns[j] = _column(columns[j], sep == "\t")
    except _Bad as bad:
        raise _locate_value(source, bad, sep) from None
    return Rows(zip(*columns))


def _regular(body: str, sep: str, arity: int) -> bool:
    """Whether every line of `body` (no final newline) has exactly `arity` fields and none is blank:
    the file's separators and newlines, in order, must be `arity - 1` separators then a newline, repeated.
    Compared as bytes at C speed, without a list of lines."""
    if body.startswith("\n") or body.endswith("\n") or "\n\n" in body:  # a blank line: skipped, not a field
        return False
    marks = body.encode().translate(None, _NOT_SEPARATORS[sep])
    lines = marks.count(b"\n") + 1
    line = sep.encode() * (arity - 1) + b"\n"
    return len(marks) + 1 == len(line) * lines and marks + b"\n" == line * lines


def _column(column: list[str], quoting: bool) -> list:
    """The values of one column: integers at C speed when every field is one, else field by field."""
    joined = "".join(column)
    longest = max(map(len, column))
    if longest > MAX_VALUE_CHARS:
        field = next(f for f in column if len(f) == longest)
        raise _Bad(field, f"a field of {longest:,} characters is longer than crl reads ({MAX_VALUE_CHARS:,})")
    if longest <= MAX_DIGITS and _NOT_DIGITS.search(joined) is None:
        try:
            values = list(map(int, column))
        except ValueError:
            pass  # a field such as "-" or "1-2": a symbol, found below
        else:
            return values
    return _by_field(column, quoting and '"' in joined)


def _by_field(column: list[str], quoting: bool) -> list:
    from crl.program.program import value_problem

    seen: dict[str, int | str] = {}
    out = []
    for field in column:
        value = seen.get(field)
        if value is None:
            if _INTEGER.match(field):
                value = _integer(field)
            elif quoting and field.startswith('"'):
                if not _CRL_STRING.match(field):
                    raise _Bad(field, "a field that starts with '\"' is a quoted symbol, and this one is not closed "
                               "as one", 'write it as a crl string, e.g. "New \\"York\\"", or drop the quotes')
                value = sys.intern(_unescape(field))
            else:
                value = sys.intern(field)
            problem = value_problem(value)
            if problem:
                raise _Bad(field, f"the value {problem}")
            seen[field] = value
        out.append(value)
    return out


def _integer(field: str) -> int:
    """The integer of a field of digits; past the limit the digits alone are the error, since converting
    them would take time quadratic in their number."""
    from crl.program.program import value_problem

    if len(field) - field.startswith("-") > MAX_DIGITS:
        raise _Bad(field, f"the value {value_problem(INT_LIMIT)}", "keep integers within the limit of "
                   "docs/proof-format.md")
    return int(field)


def _unescape(literal: str) -> str:
    table = {"n": "\n", "t": "\t", '"': '"', "\\": "\\"}
    return re.sub(r"\\(.)", lambda m: table.get(m.group(1), m.group(1)), literal[1:-1])


def _locate_arity(source: Source, arity: int, pred: str, where: Span | None, sep: str):
    """Raise arity_mismatch at the first line without `arity` fields (in text order of the file)."""
    number = 0
    for line in source.text.split("\n"):
        number += 1
        if line and line.count(sep) != arity - 1:
            fields = line.count(sep) + 1
            col = len(line) + 1 if fields < arity else _nth(line, sep, arity) + 1
            notes = ((f"{pred} has {arity} argument{'s' * (arity != 1)} here", where),) if where else ()
            raise ProgramError(f"this line has {fields} field{'s' * (fields != 1)}, but {pred} has arity {arity}",
                               Span(source, number, col, number, col + 1), code="arity_mismatch", notes=notes,
                               hint="separate fields with one tab; one fact a line" if sep == "\t"
                               else "separate fields with a comma; quote a field that holds one")
    raise AssertionError("no line has the wrong number of fields")


def _nth(line: str, sep: str, count: int) -> int:
    """The offset after the `count`-th separator of `line`."""
    at = -1
    for _ in range(count):
        at = line.index(sep, at + 1)
    return at + 1


def _locate_value(source: Source, bad: _Bad, sep: str) -> InputError:
    """The error for the first occurrence of the bad field, at its line and column."""
    number = 0
    for line in source.text.split("\n"):
        number += 1
        col = 1
        for field in line.split(sep):
            if field == bad.field:
                return InputError(bad.message, Span(source, number, col, number, col + max(1, len(field))),
                                  code="bad_value", hint=bad.hint)
            col += len(field) + 1
    return InputError(bad.message, code="bad_value", hint=bad.hint)


def _quoted_csv(lines: list[str], source: Source, arity: int | None, pred: str, where: Span | None) -> Rows:
    """CSV with quoted fields, line by line (RFC 4180 quoting, without fields that span lines)."""
    from crl.program.program import value_problem

    rows = set()
    numbers = [i for i, line in enumerate(source.text.split("\n"), 1) if line]
    for number, line in zip(numbers, lines):
        row, col = [], 0
        while True:
            match = _CSV_FIELD.match(line, col)
            if match is None:
                span = Span(source, number, col + 1, number, col + 2)
                raise InputError("a quote inside a field that is not quoted, or a quoted field not closed on its line",
                                 span, hint='quote the whole field and double a quote inside it: "say ""hi"""')
            quoted, plain = match.group(1), match.group(2)
            span = Span(source, number, col + 1, number, match.end() + 1)
            if len(match.group()) > MAX_VALUE_CHARS:
                raise InputError(f"a field of {len(match.group()):,} characters is longer than crl reads "
                                 f"({MAX_VALUE_CHARS:,})", span, code="bad_value")
            try:
                value = sys.intern(quoted.replace('""', '"')) if quoted is not None else (
                    _integer(plain) if _INTEGER.match(plain) else sys.intern(plain))
            except _Bad as bad:
                raise InputError(bad.message, span, code="bad_value", hint=bad.hint) from None
            if problem := value_problem(value):
                raise InputError(f"the value {problem}", span, code="bad_value")
            row.append(value)
            col = match.end()
            if col == len(line):
                break
            col += 1  # the comma
        if arity is None:
            arity = len(row)
        if len(row) != arity:
            notes = ((f"{pred} has {arity} argument{'s' * (arity != 1)} here", where),) if where else ()
            raise ProgramError(f"this line has {len(row)} field{'s' * (len(row) != 1)}, but {pred} has arity "
                               f"{arity}", Span(source, number, 1, number, len(line) + 1), code="arity_mismatch",
                               notes=notes, hint="separate fields with a comma; quote a field that holds one")
        rows.add(tuple(row))
    return Rows(rows)


def _parquet(path: Path, shown: str, arity: int | None, pred: str, span: Span | None) -> Rows:
    try:
        import pyarrow.parquet as pq
        import pyarrow.types as pt
    except ImportError:
        raise InputError(f"reading {shown} needs pyarrow, which is not installed", span,
                         hint="pip install 'crl[parquet]'") from None
    try:
        table = pq.read_table(path)
    except Exception as exc:  # pyarrow raises its own hierarchy for a file that is not Parquet
        raise InputError(f"cannot read {shown} as Parquet: {exc}", span) from None
    if arity is not None and table.num_columns != arity:
        raise ProgramError(f"{shown} has {table.num_columns} columns, but {pred} has arity {arity}", span,
                           code="arity_mismatch")
    columns = []
    for j, (name, column) in enumerate(zip(table.column_names, table.columns), 1):
        where = f"{shown}: column {j} ({name})"
        if column.null_count:
            raise InputError(f"{where} has {column.null_count} empty (null) values; a fact has a value in every "
                             "argument", span)
        if pt.is_integer(column.type):
            columns.append(column.to_pylist())
        elif pt.is_string(column.type) or pt.is_large_string(column.type):
            values = column.to_pylist()
            longest = max(map(len, values), default=0)
            if longest > MAX_VALUE_CHARS:
                raise InputError(f"{where} holds a value of {longest:,} characters, longer than crl reads "
                                 f"({MAX_VALUE_CHARS:,})", span)
            columns.append(list(map(sys.intern, values)))
        else:
            raise InputError(f"{where} is of type {column.type}; crl reads integer and string columns", span,
                             hint="cast the column to int64 or string before writing the file")
    return Rows(zip(*columns))


def folder_inputs(folder: str | Path) -> list[n.Input]:
    """One `Input` (without a span) per fact file of `folder`: PRED.tsv, PRED.facts, PRED.csv or PRED.parquet.

    Other files are ignored; two files for one predicate, or a file name that is not a predicate
    name, are errors.
    """
    root = Path(folder)
    if not root.is_dir():
        raise InputError(f"--facts {folder}: {'no such folder' if not root.exists() else 'not a folder'}",
                         hint="--facts names a folder holding PRED.tsv or PRED.csv files")
    found: dict[str, Path] = {}
    for path in sorted(root.iterdir()):
        if path.suffix.lower() not in FORMATS:
            continue
        pred = path.stem
        if not _PREDICATE.match(pred) or pred in n.RESERVED:
            raise InputError(f"{path}: {pred!r} is not a predicate name", hint="name fact files after their "
                             "predicate, a lowercase name: edge.tsv")
        if pred in found:
            raise InputError(f"two fact files for {pred}: {found[pred]} and {path}", hint="keep one of them")
        found[pred] = path
    return [n.Input(pred, str(path)) for pred, path in found.items()]
