"""Rules -> SQL: what a stratum becomes on a SQL engine, and whether it can become SQL at all.

Owns: `column_types` (each predicate column is integers or symbols, inferred from the input
facts and the rules), `eligible` (why a stratum must stay in Python, or None), and `translate`
(one rule variant as a SELECT over numbered tables). Does not own: running the SQL or moving
facts (crl/engine/duck.py), nor the meaning of a builtin (crl/program/arith.py).

Semantics are crl's, never the SQL engine's:
- every value is a BIGINT: an integer as itself, a symbol as `SYM_BASE` (2^62) plus its number in
  an intern table. A column holds only integers (`INT`, all of 64 bits), only symbols (`SYM`), or
  both (`MIXED`): there an integer must be below 2^62, so the two ranges are disjoint and `1` and
  `"1"` stay different. An `INT` value meeting a `MIXED` one (a join, `=`, `!=`, a negated atom)
  is compared only when it is below 2^62 (at or above it, it equals no value of a mixed column);
  an `INT` value stored into a `MIXED` column is checked (`error()` at 2^62 or more, and Python
  then evaluates the stratum). `INT` against `SYM` is statically false (the rule variant is
  dropped), `!=` across them statically true. An integer outside 64 bits (`BAD`) keeps the stratum
  in Python.
- a table's `INT` column is stored as a 32-bit INTEGER when every value it can ever hold provably fits
  (`Schema.narrow`: its input facts fit, and every rule writes into it only a constant that fits or a
  variable read from such a column); a fact then takes less memory and its joins hash less. Arithmetic
  is always on BIGINT, and a value that would not fit makes DuckDB raise (Python then takes the stratum).
- arithmetic and ordering over a symbol or mixed column keep the stratum in Python, where they
  raise `type_error` exactly when a rule reaches them.
- `/` and `mod` are DuckDB's `//` and `%` on BIGINT, which truncate toward zero like crl's;
  shifts check their count is within 0..63 (`error()` otherwise); overflow, division by zero
  and a bad shift raise in DuckDB, and the runner then evaluates the stratum in Python, which
  gives crl's answer or crl's error: never a wrapped or NULL value.
- negation is `NOT EXISTS` over a table of a completed stratum (never `NOT IN`).

Invariant, as in compile.py: no byte of user text reaches SQL. Tables are `t<number>`,
columns `c<position>`, symbols are numbers, and a comment names a rule by its number only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import itemgetter

from crl.engine.joins import plan_rule
from crl.program import Program
from crl.program.clauses import Clause
from crl.syntax import nodes as n

NONE, INT, SYM, MIXED, BAD = "none", "int", "sym", "mixed", "bad"  # a column's kind; NONE: never a value;
# BAD: an integer beyond 64 bits (or beyond 2^62 beside symbols), which SQL cannot hold crl's way
INT64 = (-(2**63), 2**63 - 1)
INT32 = (-(2**31), 2**31 - 1)
SYM_BASE = 2**62  # symbol number k is SYM_BASE + k; in a MIXED column every integer is below SYM_BASE
_CMP = {"=": "=", "!=": "<>", "<": "<", "<=": "<=", ">": ">", ">=": ">="}
_OPS = {"+": "+", "-": "-", "*": "*", "/": "//", "mod": "%", "band": "&", "bor": "|"}


class Ineligible(Exception):
    """The stratum cannot be SQL; the message says why (shown by `crl show strata`)."""


def join_kind(a: str, b: str) -> str:
    if a == NONE or a == b:
        return b
    if b == NONE:
        return a
    return BAD if BAD in (a, b) else MIXED


def value_kind(value) -> str:
    if type(value) is int:
        return INT if INT64[0] <= value <= INT64[1] else BAD
    return SYM


def fact_kinds(rows, arity: int) -> list[str]:
    """The kind of each column of a set of input tuples."""
    kinds = [NONE] * arity
    for p in range(arity):
        seen = {type(row[p]) for row in rows}
        if seen - {str, int}:
            kinds[p] = BAD
        elif str in seen:
            ints = [row[p] for row in rows if type(row[p]) is int]
            kinds[p] = SYM if not ints else MIXED if INT64[0] <= min(ints) and max(ints) < SYM_BASE else BAD
        elif seen:
            column = [row[p] for row in rows]
            kinds[p] = INT if INT64[0] <= min(column) and max(column) <= INT64[1] else BAD
    return kinds


@dataclass
class Schema:
    """Every predicate's column kinds and table number; symbols interned to numbers."""

    kinds: dict[str, list[str]]
    tables: dict[str, int]
    symbols: dict[str, int] = field(default_factory=dict)
    names: list[str] = field(default_factory=list)
    narrow: dict[str, list[bool]] = field(default_factory=dict)  # pred -> per column: stored as a 32-bit INTEGER

    def table(self, pred: str) -> str:
        return f"t{self.tables[pred]}"

    def column_type(self, pred: str, p: int) -> str:
        """The SQL type a table stores column `p` of `pred` as."""
        columns = self.narrow.get(pred, ())
        return "INTEGER" if p < len(columns) and columns[p] else "BIGINT"  # a 0-ary table's `z`: BIGINT

    def intern(self, symbol: str) -> int:
        number = self.symbols.get(symbol)
        if number is None:
            number = self.symbols[symbol] = SYM_BASE + len(self.names)
            self.names.append(symbol)
        return number

    def encode(self, value, kind: str) -> int:
        """The BIGINT of a value in a column of `kind`; ValueError when it does not fit (Python takes over)."""
        if type(value) is str:
            if kind in (SYM, MIXED):
                return self.intern(value)
        elif type(value) is int:
            if kind == INT and INT64[0] <= value <= INT64[1] or kind == MIXED and INT64[0] <= value < SYM_BASE:
                return value
        raise ValueError(f"a value that a {kind} column cannot hold")

    def decode(self, number: int, kind: str):
        if kind == SYM or kind == MIXED and number >= SYM_BASE:
            return self.names[number - SYM_BASE]
        return number


def column_types(program: Program) -> Schema:
    """Column kinds of every predicate: input facts as they are, derived ones by a fixpoint over the rules."""
    kinds = {pred: [NONE] * arity for pred, (arity, _) in program.arities.items()}
    for pred, rows in program.facts.items():
        kinds[pred] = [join_kind(a, b) for a, b in zip(kinds[pred], fact_kinds(rows, len(kinds[pred])))]
    schema = Schema(kinds, {pred: i for i, pred in enumerate(sorted(program.arities))})
    changed = True
    while changed:
        changed = False
        for clause in program.rules:
            head = _rule_kinds(clause, schema)
            if head is None:
                continue
            old = kinds[clause.head.pred]
            new = [join_kind(a, b) for a, b in zip(old, head)]
            if new != old:
                kinds[clause.head.pred] = new
                changed = True
    schema.narrow = _narrow(program, kinds)
    return schema


def _fits(value) -> bool:
    return type(value) is int and INT32[0] <= value <= INT32[1]


def _narrow(program: Program, kinds: dict[str, list[str]]) -> dict[str, list[bool]]:
    """Per predicate and column, whether every value it can hold fits 32 bits: the greatest fixpoint of
    "an INT column whose input facts fit, into which every rule writes a constant that fits or a variable
    that a positive body atom reads from such a column" (so by induction over derivations every fact fits)."""
    narrow = {pred: [k == INT for k in ks] for pred, ks in kinds.items()}
    for pred, rows in program.facts.items():
        for p in range(len(narrow[pred])):
            if narrow[pred][p] and rows:  # an INT column: integers only, so its least and greatest decide
                column = list(map(itemgetter(p), rows))
                narrow[pred][p] = _fits(min(column)) and _fits(max(column))
    changed = True
    while changed:
        changed = False
        for clause in program.rules:
            head = narrow[clause.head.pred]
            for p, arg in enumerate(clause.head.args):
                if head[p] and not _writes_narrow(clause, arg, narrow):
                    head[p] = False
                    changed = True
    return narrow


def _writes_narrow(clause: Clause, arg, narrow) -> bool:
    if isinstance(arg, n.Const):
        return _fits(arg.value)
    return isinstance(arg, n.Var) and _read_narrow(clause, arg.name, narrow)


def _read_narrow(clause: Clause, name: str, narrow) -> bool:
    """Whether a positive body atom reads variable `name` from a column that fits 32 bits."""
    return any(isinstance(a, n.Var) and a.name == name and narrow[atom.pred][q]
               for atom in clause.positives for q, a in enumerate(atom.args))


def _rule_kinds(clause: Clause, schema: Schema) -> list[str] | None:
    """The kinds of the head's columns, or None when the rule can never fire (kinds conflict)."""
    try:
        variant = translate(clause, None, schema, kinds_only=True)
    except Ineligible:
        return [MIXED] * clause.head.arity
    return None if variant is None else variant.head_kinds


def eligible(program: Program, layer, schema: Schema) -> str | None:
    """Why `layer` must be evaluated in Python, or None when every rule of it can be SQL."""
    for clause in layer.rules:
        for pred in [clause.head.pred] + [lit.pred if isinstance(lit, n.Atom) else lit.atom.pred
                                          for lit in clause.body if not isinstance(lit, n.Comparison)]:
            if BAD in schema.kinds[pred]:
                return f"{_name(pred)}/{len(schema.kinds[pred])} holds an integer beyond 64 bits (or of 2^62 " \
                       "or more in a column that also holds symbols)"
        for delta in [None] + [i for i, lit in enumerate(clause.body)
                               if isinstance(lit, n.Atom) and lit.pred in layer.predicates]:
            try:
                translate(clause, delta, schema, kinds_only=True)
            except Ineligible as exc:
                return f"rule r{clause.id}: {exc}"
    return None


def _name(pred: str) -> str:
    return pred if n._BARE_SYMBOL.match(pred) else "a predicate"


@dataclass
class Variant:
    """One rule variant as SQL: `select` yields head columns, then the rule id and its substitution."""

    clause: Clause
    delta_index: int | None
    select: str
    head_kinds: list[str]
    subst: list[tuple[str, str]]      # (variable, kind) stored as v0, v1, ... in this order; a variable that
    # is an argument of the head is not among them (the fact holds its value)


def key_columns(arity: int) -> list[str]:
    """A table's fact columns; a 0-ary relation has one constant column `z` (SQL has no empty rows)."""
    return [f"c{p}" for p in range(arity)] or ["z"]


def translate(clause: Clause, delta_index: int | None, schema: Schema, *, kinds_only: bool = False,
              delta_table=None, full_table=None, width: int = 0) -> Variant | None:
    """The SELECT of one rule variant (`delta_index` reads the delta table), or None if it can never fire.

    Joins follow the Python engine's plan (crl/engine/joins.py), so variables are bound in the
    same order. `width`: how many substitution columns to emit (NULL-padded), so that every rule
    of a predicate yields the same shape. Raises `Ineligible` for what SQL cannot do crl's way.
    """
    full_table = full_table or schema.table
    delta_table = delta_table or (lambda pred: schema.table(pred) + "_d")
    env: dict[str, str] = {}
    kind: dict[str, str] = {}
    froms: list[str] = []
    wheres: list[str] = []

    def expr(term) -> tuple[str, str]:
        if isinstance(term, n.Const):
            k = value_kind(term.value)
            if k == BAD:
                raise Ineligible(f"the integer {term.value} is beyond 64 bits")
            return (f"{int(term.value)}::BIGINT" if k == INT else f"{schema.intern(term.value)}::BIGINT"), k
        if isinstance(term, n.Var):
            return env[term.name], kind[term.name]
        if isinstance(term, n.Negate):
            inner, k = expr(term.operand)
            _need_int(k, "-")
            return f"(-CAST({inner} AS BIGINT))", INT
        left, lk = expr(term.left)
        right, rk = expr(term.right)
        _need_int(lk, term.op)
        _need_int(rk, term.op)
        # on 64 bits whatever the columns store (a narrow column's values are INTEGER)
        left, right = f"CAST({left} AS BIGINT)", f"CAST({right} AS BIGINT)"
        if term.op in _OPS:
            return f"({left} {_OPS[term.op]} {right})", INT
        if term.op == "bxor":
            return f"xor({left}, {right})", INT
        shift = "<<" if term.op == "bshl" else ">>"
        return (f"(CASE WHEN {right} BETWEEN 0 AND 63 THEN {left} {shift} {right} "
                f"ELSE error('shift count outside 0..63') END)"), INT

    for step in plan_rule(clause, delta_index):
        lit = step.literal
        if step.kind in ("scan", "member"):
            alias = f"a{step.body_index}"
            table = delta_table(lit.pred) if step.source == "delta" else full_table(lit.pred)
            froms.append(f"{table} AS {alias}")
            cols = schema.kinds[lit.pred]
            for p, arg in enumerate(lit.args):
                column = f"{alias}.c{p}"
                if isinstance(arg, n.Var) and arg.name not in env:
                    env[arg.name], kind[arg.name] = column, cols[p]
                    continue
                value, k = expr(arg)
                if not _compatible(k, cols[p]):
                    return None  # an integer never equals a symbol: this variant never fires
                wheres.append(equal(column, cols[p], value, k))
        elif step.kind == "absent":
            atom = lit.atom
            alias = f"n{step.body_index}"
            cols = schema.kinds[atom.pred]
            conds = []
            impossible = False
            first: dict[str, int] = {}
            for p, arg in enumerate(atom.args):
                if isinstance(arg, n.Var) and arg.name in clause.existential:
                    if arg.name in first:
                        q = first[arg.name]
                        if not _compatible(cols[p], cols[q]):
                            impossible = True
                        conds.append(equal(f"{alias}.c{p}", cols[p], f"{alias}.c{q}", cols[q]))
                    first.setdefault(arg.name, p)
                    continue
                value, k = expr(arg)
                if not _compatible(k, cols[p]):
                    impossible = True  # no fact can match, so the negation always holds
                conds.append(equal(f"{alias}.c{p}", cols[p], value, k))
            if not impossible:
                where = f" WHERE {' AND '.join(conds)}" if conds else ""
                wheres.append(f"NOT EXISTS (SELECT 1 FROM {full_table(atom.pred)} AS {alias}{where})")
        elif step.kind == "bind":
            target_is_left = isinstance(lit.left, n.Var) and lit.left.name == step.target
            env[step.target], kind[step.target] = expr(lit.right if target_is_left else lit.left)
        elif step.kind == "solve":
            _, k = expr(step.known)
            if k == SYM:
                return None  # `K = X + e` never holds for a symbol K
            env[step.target], kind[step.target] = expr(step.solved)[0], INT
        else:  # test
            left, lk = expr(lit.left)
            right, rk = expr(lit.right)
            if lit.op in ("=", "!="):
                if not _compatible(lk, rk):
                    if lit.op == "=":
                        return None
                    continue
                same = equal(left, lk, right, rk)
                wheres.append(same if lit.op == "=" else f"NOT ({same})")
                continue
            _need_int(lk, lit.op)
            _need_int(rk, lit.op)
            wheres.append(f"{left} {_CMP[lit.op]} {right}")
    head = [expr(arg) for arg in clause.head.args]
    head_kinds = [k for _, k in head]
    # a variable the head holds as an argument is read off the fact itself, so it is not stored
    in_head = {a.name for a in clause.head.args if isinstance(a, n.Var)}
    subst = [(name, kind[name]) for name in clause.variables()
             if name in env and _from_atom(clause, name) and name not in in_head]
    if kinds_only:
        return Variant(clause, delta_index, "", head_kinds, subst)
    target = schema.kinds[clause.head.pred]
    columns = [f"{_into(value, k, target[p])} AS c{p}" for p, (value, k) in enumerate(head)] or ["0::BIGINT AS z"]
    columns.append(f"{int(clause.id)} AS rule")
    columns += [f"{env[name]} AS v{i}" for i, (name, _) in enumerate(subst)]
    columns += [f"NULL::BIGINT AS v{i}" for i in range(len(subst), width)]
    select = "SELECT " + ", ".join(columns)
    if froms:
        select += " FROM " + ", ".join(froms)
    if wheres:
        select += " WHERE " + " AND ".join(wheres)
    return Variant(clause, delta_index, select, head_kinds, subst)


def _from_atom(clause: Clause, name: str) -> bool:
    """Whether a positive body atom binds `name`: those variables rebuild the premises."""
    return any(isinstance(a, n.Var) and a.name == name for atom in clause.positives for a in atom.args)


def _compatible(a: str, b: str) -> bool:
    """Whether a value of kind `a` can equal one of kind `b` (only an integer and a symbol never can)."""
    return a == NONE or b == NONE or a == b or MIXED in (a, b)


def equal(left: str, lk: str, right: str, rk: str) -> str:
    """`left = right` as crl means it: an INT value of 2^62 or more equals no value of a MIXED column."""
    if {lk, rk} == {INT, MIXED}:
        number = left if lk == INT else right
        return f"({left} = {right} AND {number} < {SYM_BASE})"
    return f"{left} = {right}"


def _into(value: str, kind: str, target: str) -> str:
    """`value` stored into a column of kind `target`: an INT going into a MIXED column is checked below 2^62."""
    if target == MIXED and kind in (INT, NONE):
        return (f"(CASE WHEN {value} < {SYM_BASE} THEN {value} "
                f"ELSE error('an integer of 2^62 or more beside symbols') END)")
    return value


def _need_int(k: str, op: str) -> None:
    if k == SYM:
        raise Ineligible(f"'{op}' over a symbol column (a type_error that Python raises when it is reached)")
    if k == MIXED:
        raise Ineligible(f"'{op}' over a column that mixes integers and symbols (a type_error on a symbol, "
                         "which Python raises when it is reached)")
    if k == BAD:
        raise Ineligible(f"'{op}' over an integer beyond 64 bits")


def subst_types(clauses, schema: Schema) -> list[str]:
    """The SQL type of each substitution column of a predicate's table, as many as the most any of its
    rules stores (the table's width): INTEGER when
    every rule storing a variable there reads it from a column that fits 32 bits, else BIGINT."""
    out: list[bool] = []
    for clause in clauses:
        variant = translate(clause, None, schema, kinds_only=True)
        if variant is None:
            continue
        for i, (name, kind) in enumerate(variant.subst):
            fits = kind == INT and _read_narrow(clause, name, schema.narrow)
            if i < len(out):
                out[i] = out[i] and fits
            else:
                out.append(fits)
    return ["INTEGER" if fits else "BIGINT" for fits in out]
