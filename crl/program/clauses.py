"""Checked Horn clauses: what a rule becomes after lowering, and the lowering pass itself.

Owns: `Clause` (a numbered rule with its source), `lower_rule` (anonymous variables renamed,
arithmetic in body atoms lifted into comparisons), `fold_fact` (a ground head evaluated),
the safety check (`unbound_variable`) and the `existential_variable` warning.

Invariant: in a lowered clause, body atoms have only variables and constants as arguments;
every variable of the head, of a comparison or of a negated atom is bound by a positive atom
or by an `X = expr` whose right side is bound — except a variable that occurs in one negated
atom and nowhere else (a renamed `_`, or a named one), which is existential there
(`Clause.existential`).
"""

from __future__ import annotations

from dataclasses import field
from functools import cached_property

from crl.errors import EvaluationError, Frozen, ProgramError, Span, frozen
from crl.program import arith
from crl.syntax import nodes as n


@frozen
class Clause(Frozen):
    """A lowered rule: `head :- body.` with its number in the program and where it was written."""

    id: int
    head: n.Atom
    body: tuple[n.Literal, ...]
    span: Span | None = field(default=None, compare=False)
    text: str = field(default="", compare=False)

    def __init__(self, id: int, head: n.Atom, body: tuple[n.Literal, ...], span: Span | None = None,
                 text: str = ""):
        own = self.__dict__
        own["id"] = id
        own["head"] = head
        own["body"] = body
        own["span"] = span
        own["text"] = text

    @property
    def positives(self) -> tuple[n.Atom, ...]:
        return tuple(lit for lit in self.body if isinstance(lit, n.Atom))

    @cached_property
    def existential(self) -> frozenset[str]:
        """The variables that occur only in negated atoms: `not q(X, P)` means "no q(X, P) for any P"."""
        negated = {name for lit in self.body if isinstance(lit, n.Negation) for name in n.variables(lit)}
        elsewhere = {name for part in (self.head, *self.body) if not isinstance(part, n.Negation)
                     for name in n.variables(part)}
        return frozenset(negated - elsewhere)

    @property
    def where(self) -> str:
        return str(self.span) if self.span else "<generated>"

    def __str__(self) -> str:
        if not self.body:
            return f"{self.head}."
        return f"{self.head} :- {', '.join(str(lit) for lit in self.body)}."

    def variables(self) -> list[str]:
        """The variables a substitution for this clause binds, in order of first occurrence."""
        seen: dict[str, None] = {}
        for part in (self.head, *self.body):
            if isinstance(part, n.Negation):
                continue
            for name in n.variables(part):
                seen.setdefault(name, None)
        return list(seen)


def _is_simple(term: n.Term) -> bool:
    return isinstance(term, (n.Var, n.Const))


def lower_rule(rule: n.Rule, number: int) -> Clause:
    """Rename `_` apart, lift arithmetic out of body atoms, then check safety.

    >>> from crl.syntax.parse import parse_text
    >>> str(lower_rule(parse_text("p(X) :- q(X, _, X + 1), not r(X, _).").items[0], 0))
    'p(X) :- q(X, _1, _2), _2 = X + 1, not r(X, _3).'
    """
    taken = {name for part in (rule.head, *rule.body) for name in n.variables(part)}
    counter = 0

    def fresh() -> str:
        nonlocal counter
        while True:
            counter += 1
            name = f"_{counter}"
            if name not in taken:
                taken.add(name)
                return name

    for term in rule.head.args:
        for var in _vars_with_spans(term):
            if var.name == "_":
                raise ProgramError("'_' in a rule head stands for no value", var.span, code="unbound_variable",
                                   hint="every head argument must be bound by the body; name the variable")

    def rename(term: n.Term) -> n.Term:
        if isinstance(term, n.Var) and term.name == "_":
            return n.Var(fresh(), term.span)
        if isinstance(term, n.Binary):
            return n.Binary(term.op, rename(term.left), rename(term.right), term.span)
        if isinstance(term, n.Negate):
            return n.Negate(rename(term.operand), term.span)
        return term

    body: list[n.Literal] = []
    lifted_after: list[n.Literal] = []
    for lit in rule.body:
        if isinstance(lit, n.Atom):
            args, extra = _lift(tuple(rename(a) for a in lit.args), fresh)
            body.append(n.Atom(lit.pred, args, lit.span))
            lifted_after.extend(extra)
        elif isinstance(lit, n.Negation):
            args, extra = _lift(tuple(rename(a) for a in lit.atom.args), fresh)
            body.extend(extra)
            body.append(n.Negation(n.Atom(lit.atom.pred, args, lit.atom.span), lit.span))
        else:
            body.append(n.Comparison(lit.op, rename(lit.left), rename(lit.right), lit.span))
    # Lifted equalities go right after the positive atoms they came from, keeping program order otherwise.
    ordered: list[n.Literal] = []
    pending = list(lifted_after)
    for lit in body:
        ordered.append(lit)
        if isinstance(lit, n.Atom):
            mine = [c for c in pending if isinstance(c.left, n.Var) and c.left.name in {a.name for a in lit.args
                                                                                        if isinstance(a, n.Var)}]
            ordered.extend(mine)
            pending = [c for c in pending if c not in mine]
    clause = Clause(number, rule.head, tuple(ordered + pending), rule.span, rule.text or str(rule))
    check_safety(clause)
    return clause


def _lift(args: tuple[n.Term, ...], fresh) -> tuple[tuple[n.Term, ...], list[n.Comparison]]:
    out, extra = [], []
    for arg in args:
        if _is_simple(arg):
            out.append(arg)
        else:
            var = n.Var(fresh(), arg.span)
            out.append(var)
            extra.append(n.Comparison("=", var, arg, arg.span))
    return tuple(out), extra


def _vars_with_spans(term) -> list[n.Var]:
    out, stack = [], [term]
    while stack:
        node = stack.pop()
        if isinstance(node, n.Var):
            out.append(node)
        elif isinstance(node, n.Binary):
            stack += [node.right, node.left]
        elif isinstance(node, n.Negate):
            stack.append(node.operand)
        elif isinstance(node, n.Atom):
            stack += list(reversed(node.args))
        elif isinstance(node, n.Negation):
            stack.append(node.atom)
        elif isinstance(node, n.Comparison):
            stack += [node.right, node.left]
    return out


def bound_variables(body: tuple[n.Literal, ...]) -> set[str]:
    """Variables bound by positive atoms, closed under `X = expr` with `expr` bound."""
    bound = {name for lit in body if isinstance(lit, n.Atom) for name in n.variables(lit)}
    changed = True
    while changed:
        changed = False
        for lit in body:
            if isinstance(lit, n.Comparison) and lit.op == "=":
                for target, source in ((lit.left, lit.right), (lit.right, lit.left)):
                    if (isinstance(target, n.Var) and target.name not in bound
                            and all(v in bound for v in n.variables(source))):
                        bound.add(target.name)
                        changed = True
    return bound


def check_safety(clause: Clause) -> None:
    """Raise `unbound_variable` for the first head, negated or comparison variable nothing binds.

    A variable of one negated atom that occurs nowhere else is existential there; one shared by
    two negated atoms and nothing else is unsafe, since nothing says whether they mean one value.
    """
    bound = bound_variables(clause.body)
    places = [("the head", clause.head)] + [(_place(lit), lit) for lit in clause.body if not isinstance(lit, n.Atom)]
    for place, part in places:
        for var in _vars_with_spans(part):
            if var.name in bound:
                continue
            if var.name in clause.existential:
                negations = [lit for lit in clause.body if isinstance(lit, n.Negation) and var.name in n.variables(lit)]
                if len(negations) == 1:
                    continue  # `not edge(X, _)`, `not s(X, P, P)`: existential inside the negation.
                raise ProgramError(f"variable {var.name} occurs only in negated atoms, and in {len(negations)} of them "
                                   f"({negations[0]}, {negations[1]}): nothing says whether they mean one value",
                                   var.span or clause.span, code="unbound_variable",
                                   hint=f"bind {var.name} with a positive atom, or give each negated atom a variable "
                                   f"of its own ({var.name}1, {var.name}2) to mean 'for no value' in each")
            anonymous = was_anonymous(var)
            shown = "_" if anonymous else var.name
            raise ProgramError(f"variable {shown} in {place} is not bound by a positive body atom",
                               var.span or clause.span, code="unbound_variable",
                               hint=f"add a positive atom that binds {shown}, or bind it with {shown} = <expression>"
                               if not anonymous else "'_' matches anything only in a body atom; name the variable")


@frozen
class ProgramWarning(Frozen):
    """Something a program means that its author may not have meant; `code` is stable, as for errors."""

    code: str
    message: str
    span: Span | None
    hint: str = ""

    def __init__(self, code: str, message: str, span: Span | None, hint: str = ""):
        own = self.__dict__
        own["code"] = code
        own["message"] = message
        own["span"] = span
        own["hint"] = hint

    def __str__(self) -> str:
        where = f"{self.span}: " if self.span is not None else ""
        parts = [f"{where}warning[{self.code}]: {self.message}"]
        if self.span is not None and (excerpt := self.span.excerpt()):
            parts.append(excerpt)
        if self.hint:
            parts.append(f"hint: {self.hint}")
        return "\n".join(parts)


def existential_warnings(clause: Clause) -> list[ProgramWarning]:
    """An `existential_variable` warning for each named variable that occurs only in a negated atom.

    A name starting with `_` says the author means "any value", as `_` does, so it is not warned about.

    >>> from crl.syntax.parse import parse_text
    >>> rule = lower_rule(parse_text("p(X) :- q(X), not r(X, P, P), not s(X, _Q).").items[0], 0)
    >>> [w.message for w in existential_warnings(rule)]
    ['variable P occurs only in the negated atom not r(X, P, P): it means "for no P"']
    """
    out = []
    for lit in clause.body:
        if not isinstance(lit, n.Negation):
            continue
        warned = set()
        for var in _vars_with_spans(lit):
            if var.name in clause.existential and not var.name.startswith("_") and var.name not in warned:
                warned.add(var.name)
                out.append(ProgramWarning(
                    "existential_variable", f'variable {var.name} occurs only in the negated atom {lit}: it means '
                    f'"for no {var.name}"', var.span or clause.span,
                    hint=f"name it _{var.name} to say so and silence this warning, or bind {var.name} with a positive "
                    "atom if it should stand for one value"))
    return out


def _place(lit: n.Literal) -> str:
    return "a negated atom" if isinstance(lit, n.Negation) else "a comparison"


def was_anonymous(var: n.Var) -> bool:
    """Whether a variable is a renamed `_`: its source text is the underscore alone."""
    span = var.span
    return span is not None and span.source.line(span.line)[span.col - 1:span.end_col - 1] == "_"


def fold_fact(rule: n.Rule) -> tuple:
    """The constant arguments of a fact (its head evaluated), or an error naming a variable."""
    values = []
    for term in rule.head.args:
        variables = _vars_with_spans(term)
        if variables:
            var = variables[0]
            raise ProgramError(f"variable {var.name} in the fact {rule.head.pred} is not bound: a fact has no body",
                               var.span or rule.span, code="unbound_variable",
                               hint="facts are ground; give a constant, or add a body that binds the variable")
        try:
            values.append(arith.evaluate(term, {}))
        except arith.ArithmeticFault as fault:
            raise EvaluationError(fault.message, term.span or rule.span, code=fault.code) from None
    return tuple(values)
