"""The result of evaluation: every relation with its tuples and their provenance.

Owns: `Model`, the library's read side: `facts`, `relations`, `contains`, `query` (a
conjunction compiled as a rule over the model) and `matching` (the facts a goal atom matches),
and access to the provenance that crl/proof turns into proofs. Does not own: what a query or a
goal is and how it matches (crl/program/query.py), proofs themselves, nor what the proof layer
caches about them (crl/proof/extract.py's `Lemmas`, owned by whoever extracts proofs, such as
`crl.api.Model`).
"""

from __future__ import annotations

from crl.engine.compile import compile_probe
from crl.engine.relation import Derived, Relation
from crl.errors import EvaluationError, InternalError, UsageError
from crl.program import Program
from crl.program.query import Query, check_atom, matching, parse_query, shown_span
from crl.syntax import nodes as n


class Model:
    records_premises = False
    """Set by a subclass whose derived facts evaluation records with their premises in full,
    `(rule id, premise, ...)`, instead of one `Derived(rule id, rank)` per rule run
    (crl/engine/evaluate.py): for a model that is evaluated for a long proof, whose every step
    would otherwise match its rule again (`provenance`). Costs a tuple per derived fact."""

    def __init__(self, program: Program, relations: dict[str, Relation], *, proofs: bool, complete: bool,
                 stats=None):
        self.program = program
        self._relations = relations
        self.proofs = proofs
        self.complete = complete
        self.stats = stats
        self.scope: frozenset[str] | None = None  # the derived predicates evaluated, when restricted
        self._found: dict[tuple, tuple] = {}  # (pred, args) -> premises found for a Derived provenance
        self._probes: dict[int, tuple] = {}   # rule id -> its compiled probe, and its premises of the layer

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

    def sorted_facts(self, pred: str):
        """The tuples of `pred` in crl's order (`sorted_rows`), as a sized iterable: what `crl run` prints."""
        rel = self.relation(pred)
        return sorted_rows(rel.facts) if rel is not None else []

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
        args = tuple(args)
        prov = self._relations[pred].facts[args]
        if type(prov) is Derived:
            found = self._found.get((pred, args))
            return found if found is not None else self._premises(pred, args, prov)
        return prov

    def _premises(self, pred: str, args: tuple, mark: Derived) -> tuple:
        """The premises of a tuple recorded as `mark`: the first derivation by its rule whose premises of
        its own layer all have a lower rank, as the derivation evaluation found had. Its height is then
        the tuple's rank, as a recorded first derivation's is (crl/engine/evaluate.py)."""
        probes = self._probes
        entry = probes.get(mark.rule)
        if entry is None:
            clause = next(c for c in self.program.rules if c.id == mark.rule)
            layer = self.program.strata.layers[self.program.strata.layer_of(pred)].predicates
            preds = [lit.pred for lit in clause.body if isinstance(lit, n.Atom)]
            own = [k for k, p in enumerate(preds, 1) if p in layer]
            entry = probes[mark.rule] = (compile_probe(clause, "head", self._relations).run,
                                         [(k, self._relations[preds[k - 1]].facts) for k in own])
        run, own = entry
        out: list = []
        run((args,), out)
        rank = mark.rank
        for _, prov in out:
            for k, facts in own:  # an input fact (None) has rank 0
                premise = facts[prov[k]]
                if premise is not None and premise.rank >= rank:
                    break
            else:
                self._found[(pred, args)] = prov
                return prov
        raise InternalError(f"no derivation of {n.format_fact(pred, args)} of rank below {mark.rank} by rule "
                            f"{mark.rule}; this is a bug in crl, please report it")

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

    def matching(self, atom) -> list[tuple]:
        """The facts of the model that match a goal atom (`crl.program.query.matching`), sorted."""
        rel = self.relation(atom.pred)
        return matching(self.program, atom, rel.facts if rel is not None else ())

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
            raise EvaluationError(message, shown_span(q), code=exc.code,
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

