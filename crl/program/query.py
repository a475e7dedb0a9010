"""What a query or a goal is, and which facts a goal matches.

Owns: `Query` (a checked `?-` conjunction and its answer variables), `parse_query` (text ->
Query, errors placed in the text the user wrote), `check_atom` (an atom naming a predicate the
program does not know, or with another arity, is an error, not "no answer"), `goal_atom` (a
goal is a one-atom query) and `matching` (the rows of a relation a goal atom matches).
Does not own: answering a conjunction (the engine compiles it as a rule: `Model.answers`) or
proving what matches (crl/proof).

It sits in the program layer because everything above needs it (the engine answers queries, the
proof layer proves goals, the planners parse subgoals, the api checks them before evaluating)
and it needs only the parser, a program's arities and ground arithmetic.
"""

from __future__ import annotations

from collections.abc import Collection

from crl.errors import EvaluationError, ParseError, ProgramError, Source, Span, UsageError
from crl.program import arith
from crl.program.clauses import Clause, bound_variables, lower_rule
from crl.syntax import nodes as n
from crl.syntax.parse import parse_text

TYPE_CHECKING = False  # typing.TYPE_CHECKING, without importing typing
if TYPE_CHECKING:
    from crl.program.program import Program


class Query:
    """A `?-` query: a body to answer, and the variables of its answers in order of appearance."""

    def __init__(self, body: tuple[n.Literal, ...], span: Span | None, text: str):
        self.body = body
        self.span = span
        self.text = text
        # The answer variables: those a positive atom (or an equation from them) binds.
        bound = bound_variables(body)
        seen: dict[str, None] = {}
        for lit in body:
            if not isinstance(lit, n.Negation):
                for name in n.variables(lit):
                    if name in bound and not name.startswith("_"):
                        seen.setdefault(name, None)
        self.variables = list(seen)

    def atoms(self) -> list[n.Atom]:
        """The atoms of the query, positive and negated."""
        return [lit if isinstance(lit, n.Atom) else lit.atom for lit in self.body
                if isinstance(lit, (n.Atom, n.Negation))]

    def clause(self) -> Clause:
        """The query as a rule whose head collects its answer variables."""
        head = n.Atom("?", tuple(n.Var(v) for v in self.variables), self.span)
        return lower_rule(n.Rule(head, self.body, self.span, self.text), -1)

    def __str__(self) -> str:
        return self.text or f"?- {', '.join(map(str, self.body))}."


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
    if len(module.items) > 1 or not isinstance(item, n.QueryItem):
        rest = module.items[1] if isinstance(item, n.QueryItem) else item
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
    span = shown_span(atom)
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


def shown_span(part) -> Span | None:
    """The span of a query's part, in the text the user wrote when the query came from `parse_query`."""
    span = part.span
    text = span.source.text if span is not None else ""
    if text.startswith("?- ") and text.endswith(".") and "\n" not in text:
        return _user_span(span, text[3:-1], span.source.name)
    return span


def goal_atom(goal) -> n.Atom:
    """The single atom a prove request names (constants and variables allowed): text, or a
    `Query` (from `crl.parse_query`) of one atom."""
    if not isinstance(goal, (str, Query)):
        raise UsageError(f"a goal is an atom as text, e.g. 'path(a, X)', or a Query; got {type(goal).__name__}")
    query = goal if isinstance(goal, Query) else parse_query(goal, "goal")
    if len(query.body) != 1 or not isinstance(query.body[0], n.Atom):
        raise UsageError(f"a goal is one atom, e.g. 'path(a, d)'; got {str(query)!r}",
                         hint="to prove each answer of a conjunction, name its head: add a rule and prove that")
    return query.body[0]


def matching(program: Program, atom: n.Atom, facts: Collection[tuple]) -> list[tuple]:
    """The rows of `facts` (the relation of `atom.pred`) that match a goal atom: constants (and
    ground expressions) must be equal, a variable repeated must take one value, `_` matches anything.

    A goal whose predicate the program never mentions, or mentions with another arity, is an
    error (`unknown_predicate`, `arity_mismatch`), as it is in a query.

    >>> from crl.program import Program
    >>> program = Program.from_text("e(a, b). e(b, b). e(b, c).")
    >>> matching(program, goal_atom("e(X, X)"), program.facts["e"])
    [('b', 'b')]
    """
    check_atom(program, atom, "goal")
    pattern: list = []
    for term in atom.args:
        if isinstance(term, n.Var):
            pattern.append(term.name)
        elif not n.variables(term):
            try:
                pattern.append(arith.evaluate(term, {}))
            except arith.ArithmeticFault as fault:
                raise EvaluationError(f"{fault.message}, in the goal {atom}", code=fault.code) from None
        else:
            raise UsageError(f"goal argument {term} is an expression with variables; give a constant or a variable")
    if not any(isinstance(t, n.Var) for t in atom.args):
        row = tuple(pattern)
        return [row] if row in facts else []
    out = []
    for row in facts:
        if len(row) != len(pattern):
            return []
        seen: dict[str, object] = {}
        for term, want, value in zip(atom.args, pattern, row):
            if isinstance(term, n.Var):
                if term.name == "_":
                    continue
                if seen.setdefault(term.name, value) != value:
                    break
            elif want != value:
                break
        else:
            out.append(row)
    return sorted(out, key=str)
