"""The result of evaluation: every relation with its tuples and their provenance.

Owns: `Model`, the library's read side: `facts`, `relations`, `query`, `contains`, and
access to the provenance that crl/proof turns into proofs. Does not own: proofs themselves,
nor what the proof layer caches about them (crl/proof/extract.py's `Lemmas`, owned by whoever
extracts proofs, such as `crl.api.Model`).
"""

from __future__ import annotations

from crl.engine.relation import Relation
from crl.errors import EvaluationError, ParseError, ProgramError, Source, Span, UsageError
from crl.program import Program, Query
from crl.syntax import nodes as n
from crl.syntax.parse import parse_text


def parse_query(text: str, source: str = "query") -> Query:
    """A query from text: `path(a, X)`, `?- path(a, X).` or a conjunction `p(X), q(X)`.

    One query: text after its closing `.` is an error, not silently dropped.

    >>> parse_query("path(a, X)").variables
    ['X']
    """
    if not isinstance(text, str):
        raise UsageError(f"a query is text (a str), got {type(text).__name__}",
                         hint="write an atom or a conjunction, e.g. 'path(a, X)'")
    body = text.strip()
    if body.startswith("?-"):
        body = body[2:]
    body = body.strip()
    if body.endswith("."):
        body = body[:-1].rstrip()
    if not body:
        raise UsageError("the query is empty", hint="write an atom, e.g. 'path(a, X)'")
    try:
        module = parse_text(f"?- {body}.", source)
    except ParseError as exc:
        raise _in_user_text(exc, body, source) from None
    item = module.items[0]
    if len(module.items) > 1 or not isinstance(item, n.Query):
        rest = module.items[1] if isinstance(item, n.Query) else item
        raise UsageError("a query is one conjunction of literals; the text after its '.' would be ignored",
                         _user_span(rest.span, body, source),
                         hint="ask one query at a time, or join the literals with ',' into one conjunction")
    return Query(item.body, item.span, text.strip())


def _in_user_text(exc: ParseError, body: str, source: str) -> ParseError:
    """A query's parse error placed in the text the user wrote, not in the `?- ... .` wrapped around it."""
    span = exc.span
    if span is None or span.line != 1:
        return exc
    col = span.col - 3
    if col > len(body):
        message = "the query ends too early" + (f"; {exc.message.split('; ', 1)[1]}" if "; " in exc.message else "")
        col = len(body) + 1
    else:
        message = exc.message
    user = Source(source, body)
    return ParseError(message, Span(user, 1, max(1, col), 1, max(2, col + 1)),
                      hint="a query is an atom or a conjunction, e.g. 'path(a, X), X != b'")


def _user_span(span: Span | None, body: str, source: str) -> Span | None:
    """A span of the `?- body.` text a query is parsed from, moved into `body` as the user wrote it."""
    if span is None:
        return None
    shift = 3 if span.line == 1 else 0
    end_shift = 3 if span.end_line == 1 else 0
    col = min(max(1, span.col - shift), len(body) + 1)
    return Span(Source(source, body), span.line, col, span.end_line, max(col + 1, span.end_col - end_shift))


def check_atom(program: Program, atom: n.Atom, what: str = "query") -> None:
    """Refuse an atom of a query or a goal whose predicate the program never names, or names with
    another arity: it could only ever match nothing, and saying "no" would hide the typo."""
    known = program.arities.get(atom.pred)
    span = _shown_span(atom)
    if known is None:
        names = sorted(program.arities)
        near = [name for name in names if name.lower() == atom.pred.lower() or name.startswith(atom.pred[:3])][:5]
        world = " (a world yields grid facts only for predicates its rules or `?-` queries name)" \
            if program.world is not None else ""
        raise ProgramError(f"the {what} names {atom.pred}, which the program never mentions", span,
                           code="unknown_predicate",
                           hint=(f"did you mean {', '.join(near)}? " if near else "")
                           + f"a predicate is known from a fact, a rule or a `?-` query of the program{world}")
    if known[0] != atom.arity:
        raise ProgramError(f"{atom.pred} has {known[0]} argument{'s' * (known[0] != 1)}, but the {what} "
                           f"gives {atom.arity}", span, code="arity_mismatch",
                           notes=((f"{atom.pred} has {known[0]} argument{'s' * (known[0] != 1)} here", known[1]),)
                           if known[1] else ())


def _shown_span(part) -> Span | None:
    """The span of a query's part, in the text the user wrote when the query came from `parse_query`."""
    span = part.span
    text = span.source.text if span is not None else ""
    if text.startswith("?- ") and text.endswith(".") and "\n" not in text:
        return _user_span(span, text[3:-1], span.source.name)
    return span


class Model:
    def __init__(self, program: Program, relations: dict[str, Relation], *, proofs: bool, complete: bool,
                 stats=None):
        self.program = program
        self._relations = relations
        self.proofs = proofs
        self.complete = complete
        self.stats = stats
        self.scope: frozenset[str] | None = None  # the derived predicates evaluated, when restricted

    def relation(self, pred: str) -> Relation | None:
        return self._relations.get(pred)

    def facts(self, pred: str) -> set[tuple]:
        """The tuples of `pred` (empty for a predicate the program never mentions)."""
        rel = self._relations.get(pred)
        return set(rel.facts) if rel is not None else set()

    def count(self, pred: str) -> int:
        """How many tuples `pred` has."""
        rel = self._relations.get(pred)
        return len(rel.facts) if rel is not None else 0

    def relations(self) -> dict[str, set[tuple]]:
        """Every relation of the program, input ones included, by predicate name."""
        return {pred: set(rel.facts) for pred, rel in self._relations.items()}

    def contains(self, pred: str, args: tuple) -> bool:
        """Whether the fact `pred(*args)` holds; `args` is a tuple (or list) of values."""
        if not isinstance(args, (tuple, list)):
            raise UsageError(f"contains({pred!r}, ...) needs the fact's arguments as a tuple, got {type(args).__name__}",
                             hint=f"write e.g. contains({pred!r}, ('a', 1)); a one-argument fact is (value,)")
        rel = self._relations.get(pred)
        return rel is not None and tuple(args) in rel.facts

    def provenance(self, pred: str, args: tuple):
        """None for an input fact, `(rule id, premise tuple, ...)` for a derived one; KeyError if absent."""
        return self._relations[pred].facts[tuple(args)]

    def query(self, query: str | Query) -> list[dict]:
        """Answers to a query, as dicts from its variables to values, in a stable order.

        >>> from crl.program import Program
        >>> from crl.engine import evaluate
        >>> evaluate(Program.from_text("e(a, b). e(a, c).")).query("e(a, X)")
        [{'X': 'b'}, {'X': 'c'}]
        """
        q, rows = self.answers(query)
        return [dict(zip(q.variables, row)) for row in rows]

    def answers(self, query: str | Query) -> tuple[Query, list[tuple]]:
        """The parsed query and its answer rows (values in the order of `q.variables`)."""
        q = query if isinstance(query, Query) else parse_query(query)
        return q, self._answer_rows(q)

    def _answer_rows(self, q: Query) -> list[tuple]:
        from crl.engine.compile import compile_variant

        relations = dict(self._relations)
        for atom in q.atoms():
            check_atom(self.program, atom)
            if atom.pred not in relations:
                relations[atom.pred] = Relation(atom.pred, atom.arity)
        clause = q.clause()
        head = Relation("?", len(q.variables))
        try:
            compile_variant(clause, None, relations, head, proofs=False).run()
        except EvaluationError as exc:
            # The engine names the rule a fault happened in; here that "rule" is the user's query.
            message = exc.message.replace(f", in the rule {clause.text or clause}", f", in the query {q}")
            raise EvaluationError(message, _shown_span(q), code=exc.code,
                                  hint=exc.hint.replace("this rule", "this query")) from None
        return sorted_rows(head.new)


def _order(row: tuple):
    """Integers before symbols, each in their natural order (as clingo orders terms)."""
    return tuple((0, v, "") if type(v) is int else (1, 0, v) for v in row)


def sorted_rows(rows) -> list[tuple]:
    """Tuples in a stable order: integers before symbols, each in natural order.

    Plain tuple comparison gives that order whenever no column mixes integers and symbols,
    and it is several times faster than a key function, so it is tried first.
    """
    rows = list(rows)
    try:
        rows.sort()
        if not _mixed(rows):
            return rows
    except TypeError:
        pass
    rows.sort(key=_order)
    return rows


def _mixed(rows: list[tuple]) -> bool:
    if not rows:
        return False
    kinds = [set() for _ in rows[0]]
    for row in rows:
        for kind, value in zip(kinds, row):
            kind.add(type(value))
    return any(len(kind) > 1 for kind in kinds)
