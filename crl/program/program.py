"""Syntax tree (+ grid facts) -> a checked program: clauses, input facts, queries, arities.

Owns: `Program`, the unit the engine evaluates; `build(items)` which lowers every rule, folds
facts, decodes a grid block into facts (through crl.grid) and adds the shipped dynamics, and
checks arities (`arity_mismatch`). Strata are computed on demand (`Program.strata`).

Invariant: every clause in `rules` is lowered and safe; every predicate has one arity, and
`facts` holds only tuples of that arity whose items are int or interned str. `warnings` holds
what building noticed but accepted (`ProgramWarning`s, in program order); the caller shows them.
"""

from __future__ import annotations

import copy
import functools
import sys
from dataclasses import field
from functools import cached_property
from pathlib import Path

from crl.errors import Frozen, ProgramError, Source, Span, UsageError, WorldError, frozen
from crl.program import arith
from crl.program.arith import INT_LIMIT, MAX_DEPTH, MAX_DIGITS
from crl.program.clauses import Clause, ProgramWarning, existential_warnings, fold_fact, lower_rule
from crl.program.query import Query
from crl.program.strata import Strata, stratify
from crl.syntax import nodes as n
from crl.syntax.include import load_items
from crl.syntax.parse import parse_text


class Program:
    """A checked crl program. Build it with `crl.parse` or `crl.load`.

    >>> program = Program.from_text("path(X, Y) :- edge(X, Y).")
    >>> program.add_facts("edge", [("a", "b"), ("b", 3)])
    >>> sorted(program.facts["edge"])
    [('a', 'b'), ('b', 3)]
    """

    def __init__(self, rules: list[Clause], facts: dict[str, set], queries: list[Query],
                 arities: dict[str, tuple[int, Span | None]], world=None, source: str = "inline"):
        self.rules = rules
        self.facts = facts
        self.queries = queries
        self.arities = arities
        self.world = world
        self.source = source
        self.items: list[n.Item] | None = None  # what `build` made it from, so a tool can rebuild it edited
        self.warnings: list[ProgramWarning] = []
        self.worlds = None  # with uncertain input, its possible worlds (crl/program/worlds.py); this is world 0

    @classmethod
    def from_text(cls, text: str, source: str = "inline") -> Program:
        """A program from text; `#include` paths are relative to the directory of `source`
        (the current directory for an inline source)."""
        if "#include" in text:  # parsed once, by the loader that follows the includes
            return build(load_items(source if source != "inline" else "./inline", text), source)
        return build(list(parse_text(text, source).items), source)

    @classmethod
    def from_files(cls, paths, facts=None) -> Program:
        """A program from .crl files; `facts` names a folder of fact files (PRED.tsv, ...) to read as well."""
        from crl.program.inputs import folder_inputs

        items: list[n.Item] = []
        for path in paths:
            items.extend(load_items(path))
        if facts is not None:
            items.extend(folder_inputs(facts))
        return build(items, ", ".join(str(p) for p in paths))

    @cached_property
    def strata(self) -> Strata:
        return stratify(self.rules, self.arities)

    def predicates(self) -> dict[str, int]:
        return {pred: arity for pred, (arity, _) in self.arities.items()}

    def derived(self) -> set[str]:
        return {rule.head.pred for rule in self.rules}

    def with_facts(self, changes: dict[str, tuple[set, set]]) -> Program:
        """A copy whose input facts differ by `changes` (pred -> (rows added, rows removed)).

        The rules, the strata and every cache built from the rules are shared; only the
        changed predicates' fact sets are copied.
        """
        out = copy.copy(self)
        out.facts = dict(self.facts)
        for pred, (added, removed) in changes.items():
            out.facts[pred] = (self.facts.get(pred, set()) - removed) | added
        return out

    def add_facts(self, pred: str, rows) -> None:
        """Add input facts: each row a tuple of str (a symbol) and int; checked against the arity.

        Every row is checked before any is added. A value is a plain `str` that encodes as UTF-8
        or a plain `int` of at most `MAX_DIGITS` digits: what a proof can carry (docs/proof-format.md).
        """
        if not isinstance(pred, str) or not pred:
            raise UsageError(f"a predicate name must be a non-empty string, got {pred!r}")
        if isinstance(rows, (str, bytes)) or not _iterable(rows):
            raise UsageError(f"add_facts({pred!r}, ...) needs an iterable of rows, got {type(rows).__name__}",
                             hint="write rows as a list of tuples, e.g. [('a', 1), ('b', 2)]")
        arity = self.arities.get(pred, (None, None))[0]
        checked = []
        for i, row in enumerate(rows):
            if isinstance(row, (str, int)) and not isinstance(row, bool):
                row = (row,)
            elif isinstance(row, (tuple, list)):
                row = tuple(row)
            else:
                raise UsageError(f"fact {pred}: rows[{i}] must be a tuple of str and int values, got {row!r}",
                                 hint="write rows as tuples, e.g. ('a', 1)")
            for j, value in enumerate(row):
                problem = value_problem(value)
                if problem:
                    raise UsageError(f"fact {pred}: rows[{i}][{j}] {problem}", code="bad_value",
                                     hint="give plain str or int values, e.g. str(x) or int(x)")
            if arity is None:
                arity = len(row)
            elif len(row) != arity:
                where = self.arities.get(pred, (None, None))[1]
                raise ProgramError(f"fact {pred}{row!r} (rows[{i}]) has {len(row)} argument{'s' * (len(row) != 1)}, "
                                   f"but {pred} has arity {arity}"
                                   + (f" (as at {where})" if where else ""), code="arity_mismatch")
            checked.append(tuple(sys.intern(v) if isinstance(v, str) else v for v in row))
        if arity is not None and pred not in self.arities:
            self.arities[pred] = (arity, None)
        rows = self.facts.get(pred, set())
        if type(rows) is not set:  # the frozen rows of a fact file, which a model may share: copied, never written
            rows = set(rows)
        rows.update(checked)
        self.facts[pred] = rows


def _iterable(rows) -> bool:
    try:
        iter(rows)
    except TypeError:
        return False
    return True


def value_problem(value) -> str:
    """Why a value cannot be a fact's argument, or "" when it can.

    >>> value_problem("a"), value_problem(10**5000)
    ('', 'is an integer of more than 4300 digits, more than a proof can carry')
    """
    if type(value) is int:
        if -INT_LIMIT < value < INT_LIMIT:
            return ""
        return f"is an integer of more than {MAX_DIGITS} digits, more than a proof can carry"
    if type(value) is str:
        try:
            value.encode("utf-8")
        except UnicodeEncodeError as exc:
            return f"is a string with a character UTF-8 cannot encode ({value[exc.start]!r} at index {exc.start}, " \
                   "a lone surrogate)"
        return ""
    if isinstance(value, (str, int)) and not isinstance(value, bool):
        base = "str" if isinstance(value, str) else "int"
        return f"is a {type(value).__name__}, a subclass of {base}; give a plain {base}"
    return f"is {value!r}, neither a symbol (str) nor an integer (int)"


@frozen
class Written(Frozen):
    """The facts a program's text writes of one predicate, folded: what `Program.items` keeps of them.
    `span` is the first fact's head. `build` reads it as it reads those facts."""

    pred: str
    rows: frozenset
    span: Span | None = field(default=None, compare=False)

    def __init__(self, pred: str, rows: frozenset, span: Span | None = None):
        own = self.__dict__
        own["pred"] = pred
        own["rows"] = rows
        own["span"] = span


def build(items: list[n.Item], source: str = "inline") -> Program:
    """Lower, fold and check a list of parsed items into a Program.

    With uncertain input (`one_of`, an uncertain legend character) the program is its first
    possible world, and `program.worlds` gives every world (docs/worlds.md).
    """
    from crl.program.worlds import possible_worlds

    worlds = possible_worlds(items)
    if worlds is not None:
        program = worlds.named(0, lambda: build(worlds.items(0), source))
        program.worlds = worlds
        worlds.first = program
        return program
    grids = [item for item in items if isinstance(item, n.GridBlock)]
    legends = [item for item in items if isinstance(item, n.Legend)]
    world, grid_facts = None, {}
    if len(grids) > 1:
        raise WorldError("a program can hold one grid block", grids[1].span,
                         notes=(("the first grid block is here", grids[0].span),),
                         hint="keep one map per world file")
    if grids:
        _no_clash(items)
        items = _dynamics_items() + items
        world, grid_facts = _decode_grid(grids[0], legends, _mentioned(items), _starts(items))
    elif legends:
        raise WorldError("a legend entry needs a grid block in the same program", legends[0].span)

    rules: list[Clause] = []
    facts: dict[str, set] = {}
    queries: list[Query] = []
    warnings: list[ProgramWarning] = []
    arities: dict[str, tuple[int, Span | None]] = {}

    def note_arity(atom: n.Atom) -> None:
        known = arities.get(atom.pred)
        if known is None:
            arities[atom.pred] = (atom.arity, atom.span)
        elif known[0] != atom.arity:
            notes = ((f"{atom.pred} has {known[0]} argument{'s' * (known[0] != 1)} here", known[1]),) if known[1] else ()
            raise ProgramError(f"{atom.pred} is used with {atom.arity} argument{'s' * (atom.arity != 1)} here "
                               f"and with {known[0]} elsewhere", atom.span, code="arity_mismatch", notes=notes,
                               hint="a predicate has one arity; rename one of them if they are different relations")

    first: dict[str, Span | None] = {}  # where each predicate's first written fact stands
    for item in items:
        if isinstance(item, n.Rule):
            note_arity(item.head)
            for lit in item.body:
                if isinstance(lit, n.Atom):
                    note_arity(lit)
                elif isinstance(lit, n.Negation):
                    note_arity(lit.atom)
            if item.body:
                rules.append(_shallow(lower_rule(item, len(rules))))
                warnings.extend(existential_warnings(rules[-1]))
            else:
                row = fold_fact(item)
                for value in row:  # (symbols come from text, which crl.parse and the loader check)
                    if type(value) is int and (problem := value_problem(value)):
                        raise ProgramError(f"the fact's value {problem}", item.span, code="bad_value",
                                           hint="keep integers within the limit of docs/proof-format.md")
                facts.setdefault(item.head.pred, set()).add(row)
                first.setdefault(item.head.pred, item.head.span)
        elif isinstance(item, Written):
            note_arity(n.Atom(item.pred, tuple(map(n.Const, next(iter(item.rows)))), item.span))
            facts.setdefault(item.pred, set()).update(item.rows)
            first.setdefault(item.pred, item.span)
        elif isinstance(item, n.QueryItem):
            for lit in item.body:
                if isinstance(lit, (n.Atom, n.Negation)):
                    note_arity(lit if isinstance(lit, n.Atom) else lit.atom)
            query = Query(item.body, item.span, item.text)
            warnings.extend(existential_warnings(query.clause()))  # safety checked now, with the query's own span
            queries.append(query)
    written = [Written(pred, frozenset(facts[pred]), span) for pred, span in first.items()]
    for pred, rows in grid_facts.items():
        known = arities.get(pred)
        arity = len(rows[0]) if rows else 0
        if known is None:
            arities[pred] = (arity, grids[0].origin)
        elif known[0] != arity:
            raise ProgramError(f"the grid yields {pred} with {arity} arguments, but the program uses it with "
                               f"{known[0]}", known[1], code="arity_mismatch",
                               hint=f"{pred} is part of the grid vocabulary (docs/gridworld.md); rename your relation")
        facts.setdefault(pred, set()).update(rows)
    for item in items:
        if isinstance(item, n.Input):
            _read_input(item, arities, facts)
    program = Program(rules, facts, queries, arities, world, source)
    # Kept to rebuild the program edited; a written fact is kept folded, not as its syntax node and span
    # (about 670 bytes a fact), since facts are most of a large program.
    program.items = [item for item in items if not isinstance(item, Written)
                     and not (isinstance(item, n.Rule) and not item.body)] + written
    program.warnings = warnings
    _ = program.strata  # cyclic_negation is a program error: report it when the program is built
    return program


def _read_input(item: n.Input, arities: dict, facts: dict[str, set]) -> None:
    """Add the rows of an `#input` file (or, without a span, of a `--facts` folder's file) to `facts`.

    A directive's path is relative to the file holding it; a folder's file must be of a
    predicate the program mentions, since a misspelt file name would otherwise read as no facts.
    """
    from crl.program.inputs import read_facts

    known = arities.get(item.pred)
    if item.span is None and known is None:
        raise ProgramError(f"{item.path}: the program never mentions {item.pred}", code="unknown_predicate",
                           hint="rename the file after a predicate of the program, or move it out of the folder")
    path = Path(item.span.source.name).parent / item.path if item.span is not None else Path(item.path)
    rows = read_facts(path, item.path, known[0] if known else None, pred=item.pred, span=item.span,
                      where=known[1] if known else None)
    if not rows:
        return
    if known is None:
        arities[item.pred] = (len(next(iter(rows))), item.span)
    if item.pred in facts:  # a set of its own: the file's rows are frozen (inputs.Rows), shared with the engine
        facts[item.pred] = set(facts[item.pred]) if type(facts[item.pred]) is not set else facts[item.pred]
        facts[item.pred].update(rows)
    else:
        facts[item.pred] = rows


def _no_clash(items: list[n.Item]) -> None:
    """Refuse what would make a world's rules disagree with its map, and so with the simulator
    that replays plans: a fact or rule of a predicate the map defines (a second `start`, a
    `floor` the map does not draw), or a fact of a state the dynamics derive (`at(3, 1, 0).` would
    start the agent where the map has no S). Rules extending the dynamics stay allowed."""
    from crl import grid

    derived = {item.head.pred for item in _dynamics_items() if isinstance(item, n.Rule)}
    for item in items:
        if isinstance(item, n.Input) and (item.pred in grid.VOCABULARY or item.pred in derived):
            what = "the grid defines" if item.pred in grid.VOCABULARY else "the dynamics derive"
            raise WorldError(f"an #input of {item.pred}, which {what}: the map and the rules would disagree",
                             item.span, hint="draw the map instead (docs/gridworld.md)")
        if not isinstance(item, n.Rule):
            continue
        pred = item.head.pred
        if pred in grid.VOCABULARY:
            what = "fact" if not item.body else "rule"
            raise WorldError(f"a {what} of {pred}, which the grid defines: the map and the rules would disagree",
                             item.head.span or item.span,
                             hint=f"draw it in the map instead; {', '.join(grid.VOCABULARY)} come from the grid only "
                                  "(docs/gridworld.md)")
        if pred in derived and not item.body:
            raise WorldError(f"a fact of {pred}, which the dynamics derive: the plan would not replay from the "
                             "map's start", item.head.span or item.span,
                             hint=f"{pred} follows from the map; to change where the agent may go, draw the map "
                                  "or define blocked/no_move (docs/gridworld.md)")


def _shallow(clause: Clause) -> Clause:
    """The clause, if every expression in it nests at most MAX_DEPTH operators: a proof embeds
    every rule, and the checker reads no deeper (docs/proof-format.md)."""
    terms = list(clause.head.args)
    for lit in clause.body:
        if isinstance(lit, n.Comparison):
            terms += [lit.left, lit.right]
        else:
            terms += list(lit.args if isinstance(lit, n.Atom) else lit.atom.args)
    deepest = max((arith.depth(term) for term in terms), default=0)
    if deepest > MAX_DEPTH:
        raise ProgramError(f"an expression of this rule nests {deepest} operators deep; proofs carry at most "
                           f"{MAX_DEPTH}", clause.span, code="too_complex",
                           hint="split it into several equations, e.g. Y1 = X + X + X, Y = Y1 + Y1")
    return clause


def _mentioned(items: list[n.Item]) -> set[str]:
    """The predicates a program's rules and queries name: the grid facts worth generating."""
    out: set[str] = set()
    for item in items:
        if isinstance(item, Written):
            out.add(item.pred)
        elif isinstance(item, (n.Rule, n.QueryItem)):
            atoms = ([item.head] if isinstance(item, n.Rule) else []) + list(item.body)
            for part in atoms:
                if isinstance(part, n.Atom):
                    out.add(part.pred)
                elif isinstance(part, n.Negation):
                    out.add(part.atom.pred)
    return out


def _starts(items: list[n.Item]) -> list[tuple[object, tuple, Span | None]]:
    """The agents' starts the program's facts `start_of(A, X, Y)` give beside the map (docs/agents.md)."""
    rows = []
    for item in items:
        if isinstance(item, n.Rule) and not item.body and item.head.pred == "start_of" and item.head.arity == 3:
            rows.append((fold_fact(item), item.head.span))
        elif isinstance(item, Written) and item.pred == "start_of":  # a rebuilt program keeps its facts folded
            rows += [(row, item.span) for row in sorted(item.rows, key=repr) if len(row) == 3]
    out = []
    for (number, x, y), span in rows:
        if type(x) is not int or type(y) is not int:
            raise WorldError(f"start_of({number}, {x}, {y}) needs a cell of whole numbers", span,
                             hint="write start_of(A, X, Y), X the column and Y the row from 0")
        out.append((number, (x, y), span))
    return out


def _decode_grid(block: n.GridBlock, legends: list[n.Legend], mentioned: set[str], starts=()):
    """The world of a grid block, and the grid facts of the predicates the program mentions.

    Facts nobody mentions (on a large map, `wall` and `cell` are most of them) would only
    cost memory; `crl.grid.facts(world)` gives the whole vocabulary to whoever wants it.
    """
    from crl import grid

    legend: dict[str, str] = {}
    first: dict[str, n.Legend] = {}
    for entry in legends:
        if len(entry.char) != 1:
            raise WorldError(f"a legend entry maps one character, got {entry.char!r}", entry.span)
        if entry.char in first:
            raise WorldError(f"the legend maps {entry.char!r} a second time (to {entry.pred})", entry.span,
                             notes=((f"{entry.char!r} means {first[entry.char].pred} here", first[entry.char].span),),
                             hint="a map character has one meaning; pick another character for one of them")
        first[entry.char] = entry
        legend[entry.char] = entry.pred
    try:
        world = grid.decode(block.text, block.origin, legend, starts)
    except WorldError as exc:
        entry = next((e for e in legends if e.char in exc.message or e.pred in exc.message), None)
        if entry is None or "legend" not in exc.message:
            raise
        raise WorldError(exc.message, entry.span, hint=exc.hint) from None
    return world, grid.relations(world, mentioned | set(legend.values()))


DYNAMICS_NAME = "crl/grid/dynamics.crl"
"""How the shipped dynamics are named in spans and proofs: the same on every machine, so that a
world's program digest does not depend on where crl is installed."""


@functools.cache
def _dynamics_items_cached() -> tuple[n.Item, ...]:
    from crl import grid

    text = grid.dynamics_source()
    source = Source(DYNAMICS_NAME, text)
    return parse_text(text, source).items  # the plain reader's, without lark (crl/syntax/plain.py)


def _dynamics_items() -> list[n.Item]:
    """The shipped dynamics' items: parsed once per process (they are immutable), added to every world."""
    return list(_dynamics_items_cached())
