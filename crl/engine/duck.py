"""Strata on DuckDB, chosen per stratum: semi-naive SQL with provenance as columns.

Owns: `evaluate(program, engine=...)`, which runs each stratum in Python (crl/engine/evaluate.py's
compiled rules) or on DuckDB (crl/engine/sql.py's SELECTs, driven here), `choose` (which engine
a stratum gets and why) and `sql_text` (what `crl show sql` prints). DuckDB is an optional
extra (`crl[duckdb]`, with numpy to move facts in bulk); nothing else in crl imports it.

Each DuckDB stratum keeps, per predicate, one table `t<k>(c0.., rule, rank, v0..)`: the fact,
the rule that first derived it, the iteration that did (its rank) and the rule's substitution
(the variables its positive atoms bind, less those the head holds: the fact has their values).
Iteration i computes every rule variant against the delta of i-1, drops what is already known
(an `ANTI JOIN` on the fact's columns), keeps one derivation per new fact (`DISTINCT ON`), and only then inserts, exactly
like Python's `new -> delta -> facts`; so a fact's derivation is one of least height within its stratum, as in Python, and proofs are of
the same minimal height. When a stratum ends its facts stay in DuckDB (`_Store.kept`): the model
(`_Kept`) counts them, looks them up, streams them in crl's order and reads their provenance there,
and a relation moves to Python in bulk (numpy columns) only when Python needs it: a later stratum
evaluated in Python reads it, a query joins over it, or a caller asks for `relation(pred)`. A fact's
provenance is read off its row when a proof asks for it (`DEFERRED` in `Relation.facts` once moved).

`auto`, from what benchmarks/duckdb.py measured (docs/performance.md): every stratum starts in
Python and moves to DuckDB after any iteration that derives `AUTO_DELTA` facts or more: big,
shallow recursion moves, deep narrow recursion (chains, a planner's breadth-first search, a
grid's reach) stays where an iteration costs microseconds instead of the driven loop's
milliseconds, however big its input. Without proofs, a linear stratum (one recursive CTE, whose
iterations cost microseconds inside DuckDB too) that reads at least `AUTO_INPUT` facts starts on
DuckDB. A stratum that stops at a
goal (`stop_when`) or that sql.py cannot express crl's way stays in Python. If DuckDB raises
while evaluating (64-bit overflow, division by zero, a shift count), the stratum goes on in
Python from the last state Python held, which gives crl's answer or crl's error. DuckDB's memory
is capped at `MEMORY_LIMIT`; past it, it spills to a temporary directory the store removes.
"""

from __future__ import annotations

import functools
import shutil
import tempfile
import time
import weakref

from crl import collector
from crl.engine import sql
from crl.engine.evaluate import LayerStats, Stats, _advance, _check_sizes, _growing, compile_layer, make_relations
from crl.engine.evaluate import evaluate as evaluate_python
from crl.engine.model import Model
from crl.errors import UsageError
from crl.program import Program
from crl.program.query import check_atom, matching
from crl.syntax import nodes as n

ENGINES = ("auto", "python", "duckdb")
AUTO_INPUT = 200_000
AUTO_DELTA = 20_000
SCAN_ROWS = 100_000      # a table up to this size is scanned for each fact looked up
BLOCK_ROWS = 100_000     # at most this many facts sharing a first value are fetched and kept for lookups
MEMORY_LIMIT = "7GB"     # DuckDB's buffer memory (issue 18's budget is 8 GB a process; at 5 GB the 8.9e7-fact TC spilled
#                          about 1 GB and took 147 s, at 7 GB 110 s); past it, it spills to a directory of its own
STREAM_ROWS = 65_536     # facts fetched from DuckDB at a time
AUTO_RULE = (f"python, to duckdb when an iteration derives >= {AUTO_DELTA:,} facts (big and shallow; deep strata "
             f"stay); without proofs a linear stratum reading >= {AUTO_INPUT:,} facts starts on duckdb as one "
             f"recursive CTE")


class _Deferred:
    """The provenance of a fact derived in DuckDB, not yet fetched: the model resolves it on demand."""

    __slots__ = ()
    # DuckDB derived it after every fact Python derived in its stratum (a stratum moves to DuckDB, never back):
    # the rank Model._premises compares a premise's with
    rank = float("inf")

    def __repr__(self) -> str:
        return "DEFERRED"


DEFERRED = _Deferred()


def available() -> bool:
    try:
        import duckdb  # noqa: F401
        import numpy  # noqa: F401
    except ImportError:
        return False
    return True


def _require() -> None:
    if not available():
        raise UsageError("the duckdb engine needs the duckdb and numpy packages",
                         code="missing_extra", hint="install crl[duckdb] (pip install 'crl[duckdb]'), "
                                                    "or use --engine python")


def check_engine(engine) -> None:
    if engine not in ENGINES:
        raise UsageError(f"no engine {engine!r}; the engines are {', '.join(ENGINES)}")
    if engine == "duckdb":
        _require()


def choose(program: Program, layer, schema: sql.Schema, engine: str, stop_when=None) -> tuple[str, str]:
    """The engine a stratum starts on and why: ("python" | "duckdb" | "auto", reason)."""
    if engine == "python":
        return "python", "engine python"
    if stop_when is not None and stop_when in layer.predicates:
        return "python", f"stops at the first iteration deriving {stop_when} (a breadth-first search: deep)"
    why = sql.eligible(program, layer, schema)
    if why is not None:
        return "python", why
    if engine == "duckdb":
        return "duckdb", "engine duckdb"
    if not available():
        return "python", "duckdb is not installed (crl[duckdb])"
    return "auto", AUTO_RULE


def _reads(layer) -> set[str]:
    return {lit.pred if isinstance(lit, n.Atom) else lit.atom.pred for clause in layer.rules
            for lit in clause.body if not isinstance(lit, n.Comparison)} - layer.predicates


def evaluate(program: Program, *, engine: str = "auto", proofs: bool = True, stop_when: str | None = None,
             goals=None, model_type: type[Model] = Model) -> Model:
    """The model of `program`, each stratum evaluated by the engine `choose` gives it.

    The model has the same facts as Python's, and every derived fact a derivation of the same
    least height; `model.engines` lists (stratum, engine, reason).

    >>> from crl.program import Program
    >>> model = evaluate(Program.from_text("e(1,2). e(2,3). p(X,Y) :- e(X,Y). p(X,Z) :- p(X,Y), e(Y,Z)."))
    >>> sorted(model.facts("p")), model.engines[0][:2]
    ([(1, 2), (1, 3), (2, 3)], (0, 'python'))
    >>> model.engines[0][2]
    'auto: python, to duckdb when an iteration derives >= 20,000 facts (big and shallow; deep strata stay); without proofs a linear stratum reading >= 200,000 facts starts on duckdb as one recursive CTE'
    """
    check_engine(engine)
    if engine == "python":
        model = evaluate_python(program, proofs=proofs, stop_when=stop_when, goals=goals, model_type=model_type)
        model.engines = [(layer.index, "python", "engine python") for layer in model.stats.layers]
        return model
    with collector.paused():
        return _Evaluation(program, engine, proofs, stop_when, goals).run(model_type)


class _Evaluation:
    def __init__(self, program, engine, proofs, stop_when, goals):
        self.program = program
        self.engine = engine
        self.proofs = proofs
        self.stop_when = stop_when
        self.scope = program.strata.cone(goals) if goals is not None else None
        self.relations = make_relations(program)
        self.store: _Store | None = None
        self.engines: list[tuple[int, str, str]] = []

    @functools.cached_property
    def schema(self) -> sql.Schema:
        """Every column's kind: a pass over every input fact (seconds for millions), so made only when a
        stratum may go to DuckDB: not for `auto` with proofs until an iteration is big enough to move."""
        return sql.column_types(self.program)

    def run(self, model_type):
        started = time.perf_counter()
        stats = Stats()
        complete = True
        if self.stop_when is not None and self.stop_when not in self.program.derived():
            raise UsageError(f"stop_when={self.stop_when!r} is not derived by any rule of the program",
                             hint="evaluation can stop at a predicate that rules derive, e.g. a goal")
        for layer in self.program.strata.layers:
            if self.scope is not None and not (layer.predicates & self.scope):
                continue
            t0 = time.perf_counter()
            layer_stats = LayerStats(layer.index)
            stats.layers.append(layer_stats)
            mine = [self.relations[p] for p in sorted(layer.predicates) if self.scope is None or p in self.scope]
            before = sum(len(r) for r in mine)
            if self._later(layer):  # starts in Python; whether DuckDB can take it is asked when it would move
                start, why, may_move = "python", f"auto: {AUTO_RULE}", True
            else:
                start, why = choose(self.program, layer, self.schema, self.engine, self.stop_when)
                may_move = start == "auto"
            if start == "auto":
                read = sum(self._size(p) for p in _reads(layer))
                cte = not self.proofs and read >= AUTO_INPUT and \
                    layer_sql(self.program, layer, self.schema, False, self.scope).recursive is not None
                start = "duckdb" if cte else "python"
                may_move = start == "python"
                why = f"auto: reads {read:,} facts, linear, no proofs" if cte else f"auto: {why}"
            used, iterations, complete = self._layer(layer, mine, start, why, may_move)
            self.engines.append((layer.index, used[0], used[1]))
            layer_stats.iterations = iterations
            layer_stats.derived = sum(len(r) for r in mine) - before
            layer_stats.seconds = time.perf_counter() - t0
            if not complete:
                break
        stats.seconds = time.perf_counter() - started
        stats.stopped_early = not complete
        cls = _resolving(model_type)
        model = cls(self.program, self.relations, proofs=self.proofs, complete=complete, stats=stats)
        model.scope = frozenset(self.scope) if self.scope is not None else None
        model.history = {}
        model.engines = self.engines
        model.store = self.store
        if self.store is not None and not self.proofs and not self.store.kept:
            self.store.close()
            model.store = None
        return model

    def _size(self, pred: str) -> int:
        return self.store.count(pred) if self.store is not None and pred in self.store.kept else len(self.relations[pred])

    def _layer(self, layer, mine, start: str, why: str, may_move: bool):
        """Evaluate one stratum; returns ((engine, reason), iterations, complete)."""
        names = {rel.name for rel in mine}
        if start == "duckdb":
            try:
                total = self._duck(layer, mine, 0)
                return ("duckdb", why + self.store.how), total, True
            except _Fallback as fault:
                why = f"{why}; DuckDB raised ({fault}), so evaluated in Python"
        if self.store is not None:  # Python reads the facts of lower strata in its relations
            for pred in sorted(_reads(layer) & self.store.kept):
                self.store.materialize(pred)
        # provenance as the Python engine records it: one Derived(rule, iteration) per rule run, not a tuple a fact
        clock = [1] if self.proofs else None
        once, per_delta = compile_layer(self.program, layer, self.relations, self.proofs, self.scope, clock)
        growing = _growing(layer.rules, names)
        for compiled in once:
            compiled.run()
        iteration = 1
        changed = _advance(mine)
        _check_sizes(growing, self.relations)
        stops_here = self.stop_when in layer.predicates
        while changed:
            if stops_here and self.relations[self.stop_when].facts:
                return ("python", why), iteration, False
            derived = sum(len(rel.delta) for rel in mine)
            if may_move and derived >= AUTO_DELTA and self._later(layer):
                can, reason = choose(self.program, layer, self.schema, self.engine, self.stop_when)
                if can != "auto":  # SQL cannot take it: it stays, and says why
                    why, may_move = f"auto: {reason}", False
            if may_move and derived >= AUTO_DELTA:
                try:
                    total = self._duck(layer, mine, iteration)
                    return ("duckdb", f"auto: iteration {iteration} derived {derived:,} facts, "
                                      f"moved to duckdb{self.store.how}"), total, True
                except _Fallback as fault:
                    why = f"{why}; DuckDB raised ({fault}), so stayed in Python"
                    may_move = False
            iteration += 1
            if clock is not None:
                clock[0] = iteration
            for rel, compiled in per_delta:
                if rel.delta:
                    compiled.run()
            changed = _advance(mine)
            _check_sizes(growing, self.relations)
        return ("python", why), iteration, True

    def _later(self, layer) -> bool:
        """Whether `auto` puts `layer` in Python whatever its columns hold: with proofs every stratum starts
        there (`choose` would only add why DuckDB cannot take it, which matters when it would move)."""
        return self.engine == "auto" and self.proofs and not (self.stop_when is not None
                                                               and self.stop_when in layer.predicates)

    def _duck(self, layer, mine, iteration: int) -> int:
        """Evaluate the rest of a stratum on DuckDB from iteration `iteration` (0: from scratch)."""
        if self.store is None:
            self.store = _Store(self.schema, self.relations)
        return self.store.run_layer(self.program, layer, mine, iteration, self.proofs, self.scope)


class _Fallback(Exception):
    """DuckDB refused what it was asked (overflow, division by zero, a shift): Python takes over."""


class _Store:
    """The DuckDB side of one evaluation: a connection, a table per predicate it has seen, interned symbols."""

    def __init__(self, schema: sql.Schema, relations):
        import duckdb

        self.duckdb = duckdb
        self.con = duckdb.connect(":memory:")
        # a directory of its own for what DuckDB spills past MEMORY_LIMIT, removed with the store
        self.spill = tempfile.mkdtemp(prefix="crl-duckdb-")
        self._cleanup = weakref.finalize(self, shutil.rmtree, self.spill, True)
        self.con.execute(f"SET temp_directory = '{self.spill}'")
        self.con.execute(f"SET memory_limit = '{MEMORY_LIMIT}'")
        # no statement relies on a table's row order (crl's order is an ORDER BY): unordered inserts and scans
        # use less memory and are faster
        self.con.execute("SET preserve_insertion_order = false")
        # no progress bar on the terminal for a long statement (the Python client prints one by default)
        self.con.execute("SET enable_progress_bar = false")
        self.schema = schema
        self.relations = relations
        self.loaded: set[str] = set()
        self.derived: dict[str, dict] = {}     # pred -> {rule id: substitution kinds}, for DuckDB-derived tables
        self._counts: dict[str, int] = {}
        self._blocks: dict[tuple, dict | bool] = {}  # (pred, first value) -> {rest of the key: row}, for lookups
        # the predicates of strata that ended here whose facts are in DuckDB only (their Python relations hold
        # what Python derived before the stratum moved, if anything); `materialize` moves them to Python
        self.kept: set[str] = set()
        self.proofs: dict[str, bool] = {}  # pred -> whether its table has provenance columns
        self._ranked = -1  # how many symbols `sym_rank` ranks
        self.rules: dict[int, object] = {}
        self._views: set[str] = set()  # the delta tables that are views (`_direct`)
        self.how = ""   # how the last stratum ran, for its reason: the driven loop (""), or the recursive CTE

    def close(self) -> None:
        self.con.close()
        self._cleanup()

    def columns(self, pred: str) -> list[str]:
        return sql.key_columns(len(self.schema.kinds[pred]))

    def _encode_columns(self, pred: str, rows) -> dict:
        import numpy as np

        kinds = self.schema.kinds[pred]
        rows = list(rows)
        if not kinds:
            return {"z": np.zeros(len(rows), dtype=np.int64)}
        out = {}
        for p, kind in enumerate(kinds):
            column = [row[p] for row in rows]
            try:
                if kind == sql.INT:
                    if any(type(v) is not int for v in column):
                        raise ValueError("a symbol in an integer column")
                else:
                    encode = self.schema.encode
                    column = [encode(v, kind) for v in column]
                out[f"c{p}"] = np.fromiter(column, dtype=np.int64, count=len(rows))
            except (ValueError, OverflowError) as exc:  # a value beyond what the column's kind holds in SQL
                raise _Fallback(f"{exc}") from None
        return out

    def load(self, pred: str) -> None:
        """Make the table of `pred` hold exactly its Python relation's facts (a completed relation)."""
        if pred in self.loaded:
            return
        data = self._encode_columns(pred, self.relations[pred].facts)  # noqa: F841 (read by name in the SQL)
        cols = ", ".join(f"{c}::{self.schema.column_type(pred, p)} AS {c}" for p, c in enumerate(self.columns(pred)))
        self.con.execute(f"CREATE OR REPLACE TABLE {self.schema.table(pred)} AS SELECT {cols} FROM data")
        self.loaded.add(pred)

    def run_layer(self, program, layer, mine, iteration: int, proofs: bool, scope) -> int:
        preds = [rel.name for rel in mine]
        plan = layer_sql(program, layer, self.schema, proofs, scope)
        self.how = "; one recursive CTE (no proofs, linear)" if plan.recursive is not None else ""
        try:
            for pred in sql_reads(layer):
                self.load(pred)
            return self._iterate(plan, preds, iteration, proofs)
        except (self.duckdb.Error, _Fallback) as exc:
            for pred in preds:
                for suffix in ("", "_d", "_n"):
                    self._drop(f"{self.schema.table(pred)}{suffix}")
            raise _Fallback(str(exc).splitlines()[0][:120]) from None

    def _iterate(self, plan: LayerSQL, preds: list[str], iteration: int, proofs: bool) -> int:
        con, schema = self.con, self.schema
        for pred in preds:
            table = schema.table(pred)
            cols = self.columns(pred)
            con.execute(f"DROP TABLE IF EXISTS {table}_n")
            con.execute(f"CREATE OR REPLACE TABLE {table} AS {plan.empty[pred]}")
            con.execute(f"CREATE OR REPLACE TABLE {table}_d AS {plan.empty[pred]}")
            # The facts Python holds (input facts of a derived predicate; going on from Python, also what it
            # derived so far) with their provenance left in Python (rule NULL), and the last iteration's delta.
            rel = self.relations[pred]
            for target, rows in ((table, rel.facts), (f"{table}_d", rel.delta if iteration else ())):
                if rows:
                    data = self._encode_columns(pred, rows)  # noqa: F841
                    con.execute(f"INSERT INTO {target} ({', '.join(cols)}) SELECT * FROM data")
        if plan.recursive is not None:
            return self._recursive_cte(plan, preds[0], iteration)
        if proofs and len(preds) == 1:
            return self._direct(plan, preds[0], iteration)
        first = iteration == 0
        # the predicates whose delta is not empty: what the per-delta variants of the next iteration read
        nonempty = {pred for pred in preds if self.relations[pred].delta} if iteration else set()
        while True:
            iteration += 1
            made = {}
            for pred in preds:
                selects = plan.once[pred] if first else [s for lit_pred, s in plan.per_delta[pred]
                                                          if lit_pred in nonempty]
                if selects:
                    con.execute(f"CREATE OR REPLACE TABLE {schema.table(pred)}_n AS "
                                + plan.step(pred, selects, iteration))
                    made[pred] = True
            first = False
            nonempty = set()
            for pred in preds:
                table = schema.table(pred)
                if pred in made and con.execute(f"SELECT count(*) FROM {table}_n").fetchone()[0]:
                    nonempty.add(pred)
                    con.execute(f"INSERT INTO {table} SELECT * FROM {table}_n")
                    con.execute(f"DROP TABLE {table}_d")
                    con.execute(f"ALTER TABLE {table}_n RENAME TO {table}_d")
                else:
                    con.execute(f"DROP TABLE IF EXISTS {table}_n")
                    con.execute(f"DELETE FROM {table}_d")
            if not nonempty:
                break
        self._finish(plan, preds, proofs)
        return iteration

    def _direct(self, plan: LayerSQL, pred: str, iteration: int) -> int:
        """The loop of a stratum of one predicate with proofs, without copying its new facts.

        Each iteration inserts its new facts straight into the table: the INSERT's SELECT ends in `DISTINCT
        ON`'s hash aggregate, which has read every candidate, and so the table (the anti-join), before the
        first row goes in, so it sees the table as it was before the iteration, like the staged loop above.
        The delta the next iteration reads (`t<k>_d`) is then a view of the table's rows of that rank (the
        rows appended last, so DuckDB's zone maps skip the rest) instead of a copy: with one statement per
        iteration there is no other predicate whose step could read the table mid-iteration.
        """
        con = self.con
        table = self.schema.table(pred)
        first = iteration == 0
        going = first or bool(self.relations[pred].delta)
        while True:
            iteration += 1
            selects = plan.once[pred] if first else [s for _, s in plan.per_delta[pred]]
            first = False
            new = con.execute(f"INSERT INTO {table} " + plan.step(pred, selects, iteration)).fetchone()[0] \
                if going and selects else 0
            if not new:
                break
            if f"{table}_d" not in self._views:
                con.execute(f"DROP TABLE IF EXISTS {table}_d")
                self._views.add(f"{table}_d")
            con.execute(f"CREATE OR REPLACE VIEW {table}_d AS SELECT * FROM {table} WHERE rank = {int(iteration)}")
        self._finish(plan, [pred], True)
        return iteration

    def _drop(self, name: str) -> None:
        """Drop the table `name`, or the view of that name `_direct` made, if there is one."""
        if name in self._views:
            self._views.discard(name)
            self.con.execute(f"DROP VIEW IF EXISTS {name}")
        else:
            self.con.execute(f"DROP TABLE IF EXISTS {name}")

    def _recursive_cte(self, plan: LayerSQL, pred: str, iteration: int) -> int:
        """A linear stratum without proofs as one recursive CTE; returns the iterations before it (+1).

        From scratch the recursion starts at the relation's own input facts and the rules over all facts
        (Python's first pass); going on from Python, at its last delta. What it reaches that the table lacks
        is inserted, once.
        """
        table = self.schema.table(pred)
        cols = self.columns(pred)
        base = [f"SELECT {', '.join(cols)} FROM {table}_d"] if iteration else \
            [f"SELECT {', '.join(cols)} FROM {table}"] + plan.once[pred]
        known = " AND ".join(f"f.{c} = cand.{c}" for c in cols)
        self.con.execute(f"INSERT INTO {table} SELECT * FROM ({plan.cte(pred, base)}) AS cand "
                         f"WHERE NOT EXISTS (SELECT 1 FROM {table} AS f WHERE {known})")
        self._finish(plan, [pred], False)
        return iteration + 1

    def _finish(self, plan: LayerSQL, preds: list[str], proofs: bool) -> None:
        """End a stratum: its facts stay in DuckDB (`kept`) until something needs them in Python."""
        for pred in preds:
            self._drop(f"{self.schema.table(pred)}_d")
            self.relations[pred].delta = {}
            self.loaded.add(pred)
            self.derived[pred] = plan.subst[pred]
            self.kept.add(pred)
            self.proofs[pred] = proofs
        self.rules.update({clause.id: clause for clause in plan.clauses})

    def materialize(self, pred: str) -> None:
        """Move the facts DuckDB derived for `pred` into its Python relation, in bulk; provenance stays here.

        With proofs, the facts Python held before the stratum moved to DuckDB keep their provenance (rule
        NULL in the table); without, every fact is rewritten with provenance None, as it was."""
        if pred not in self.kept:
            return
        self.kept.discard(pred)
        proofs = self.proofs[pred]
        table = self.schema.table(pred)
        derived = " WHERE rule IS NOT NULL" if proofs else ""
        rows = self.fetch(pred, f"SELECT {', '.join(self.columns(pred))} FROM {table}{derived}")
        rel = self.relations[pred]
        rel.facts.update(dict.fromkeys(rows, DEFERRED if proofs else None))
        rel.rebuild_indexes()  # every index holds exactly `facts`

    def count(self, pred: str) -> int:
        """How many facts the table of `pred` holds (a kept table never changes, so this is asked once)."""
        number = self._counts.get(pred)
        if number is None:
            number = self._counts[pred] = self.con.execute(f"SELECT count(*) FROM {self.schema.table(pred)}").fetchone()[0]
        return number

    def key(self, pred: str, args: tuple) -> list[int] | None:
        """The encoded columns of a fact, or None when no fact of `pred` can have these values."""
        kinds = self.schema.kinds[pred]
        if len(args) != len(kinds):
            return None
        out = [self.value(v, kind, self.schema.column_type(pred, p) == "INTEGER")
               for p, (v, kind) in enumerate(zip(args, kinds))]
        return None if None in out else out

    def value(self, value, kind: str, narrow: bool = False) -> int | None:
        """A value as a column of `kind` holds it, or None when no value of that column can equal it
        (`narrow`: the column is stored on 32 bits, so it holds no integer beyond them).

        Unlike `Schema.encode` this never interns: a symbol DuckDB has never seen is in no table."""
        if type(value) is str:
            return self.schema.symbols.get(value) if kind in (sql.SYM, sql.MIXED) else None
        if narrow:
            return value if type(value) is int and sql.INT32[0] <= value <= sql.INT32[1] else None
        if type(value) is int and (kind == sql.INT and sql.INT64[0] <= value <= sql.INT64[1]
                                   or kind == sql.MIXED and sql.INT64[0] <= value < sql.SYM_BASE):
            return value
        return None

    @staticmethod
    def _where(positions, prefix: str = "") -> str:
        return " AND ".join(f"{prefix}c{p} = ?" for p in sorted(positions)) or "TRUE"

    def lookup(self, pred: str, args: tuple) -> tuple | None:
        """The row of a fact (`(rule, v0, ..)` with proofs, else `(1,)`), or None when `pred` lacks it.

        No index (on 10^7 facts DuckDB's costs seconds and gigabytes to build): a small table is scanned; of
        a big one, the facts sharing the first value are fetched in one scan and kept (a proof's facts of one
        predicate often share it: the X of every path(X, _) on the way to path(X, Z)), unless they are many."""
        key = self.key(pred, args)
        if key is None:
            return None
        table, width = self.schema.table(pred), self._width(pred)
        shown = ", ".join(["rule"] + [f"v{i}" for i in range(width)]) if self.proofs[pred] else "1"
        if len(key) > 1 and self.count(pred) > SCAN_ROWS:
            block = self._blocks.get((pred, key[0]))
            if block is None:
                cols = ", ".join(self.columns(pred)[1:])
                rows = self.con.execute(f"SELECT {cols}, {shown} FROM {table} WHERE c0 = ? LIMIT {BLOCK_ROWS + 1}",
                                        key[:1]).fetchall()
                arity = len(key) - 1
                block = {tuple(row[:arity]): row[arity:] for row in rows} if len(rows) <= BLOCK_ROWS else False
                self._blocks[(pred, key[0])] = block
            if block is not False:
                return block.get(tuple(key[1:]))
        return self.con.execute(f"SELECT {shown} FROM {table} WHERE {self._where(range(len(key)))} LIMIT 1",
                                key).fetchone()

    def _width(self, pred: str) -> int:
        return max((len(s) for s in self.derived[pred].values()), default=0)

    def stream(self, pred: str, known: dict[int, object] | None = None, *, ordered: bool = False):
        """The facts of `pred` in DuckDB (those with the values `known` at their positions), decoded, in
        chunks from a cursor of their own; `ordered`: in crl's order (`sorted_rows`: integers before
        symbols, each in natural order)."""
        kinds = self.schema.kinds[pred]
        table = self.schema.table(pred)
        cols = self.columns(pred)
        params = []
        for p, value in sorted((known or {}).items()):
            key = self.value(value, kinds[p], self.schema.column_type(pred, p) == "INTEGER")
            if key is None:
                return
            params.append(key)
        where = self._where(known or {}, "t.")
        cursor = self.con.cursor()
        try:
            if ordered and kinds:
                self._ranks(cursor)
                joins, keys = [], []
                for p, kind in enumerate(kinds):
                    if kind in (sql.SYM, sql.MIXED):
                        joins.append(f"LEFT JOIN sym_rank AS s{p} ON s{p}.n = t.c{p}")
                        keys.append(f"CASE WHEN t.c{p} >= {sql.SYM_BASE} THEN {sql.SYM_BASE} + s{p}.r ELSE t.c{p} END")
                    else:
                        keys.append(f"t.c{p}")
                cursor.execute(f"SELECT {', '.join(f't.{c}' for c in cols)} FROM {table} AS t {' '.join(joins)} "
                               f"WHERE {where} ORDER BY {', '.join(keys)}", params)
            else:
                cursor.execute(f"SELECT {', '.join(f't.{c}' for c in cols)} FROM {table} AS t WHERE {where}", params)
            names, base = self.schema.names, sql.SYM_BASE
            decode = [p for p, kind in enumerate(kinds) if kind in (sql.SYM, sql.MIXED)]
            while True:
                chunk = cursor.fetchmany(STREAM_ROWS)
                if not chunk:
                    break
                if not kinds:
                    yield from [()] * len(chunk)
                elif not decode:
                    yield from chunk
                else:
                    for row in chunk:
                        row = list(row)
                        for p in decode:
                            if row[p] >= base:
                                row[p] = names[row[p] - base]
                        yield tuple(row)
        finally:
            cursor.close()

    def _ranks(self, cursor) -> None:
        """A table `sym_rank(n, r)`: each interned symbol's number and its place in Python's string order."""
        names = self.schema.names
        if self._ranked == len(names):
            return
        import numpy as np

        order = sorted(range(len(names)), key=names.__getitem__)
        ranks = np.empty(len(names), dtype=np.int64)
        ranks[order] = np.arange(len(names), dtype=np.int64)
        data = {"n": np.arange(len(names), dtype=np.int64) + sql.SYM_BASE, "r": ranks}  # noqa: F841
        cursor.execute("CREATE OR REPLACE TABLE sym_rank AS SELECT * FROM data")
        self._ranked = len(names)

    def fetch(self, pred: str, query: str) -> list[tuple]:
        result = self.con.execute(query).fetchnumpy()
        kinds = self.schema.kinds[pred]
        if not kinds:
            return [()] * len(result["z"])
        names, base = self.schema.names, sql.SYM_BASE
        columns = []
        for p, kind in enumerate(kinds):
            values = result[f"c{p}"].tolist()
            if kind == sql.SYM:
                values = [names[v - base] for v in values]
            elif kind == sql.MIXED:
                values = [names[v - base] if v >= base else v for v in values]
            columns.append(values)
        return list(zip(*columns))

    def provenance(self, pred: str, args: tuple):
        """`(rule id, premise, ...)` of a fact DuckDB derived, read off its row; KeyError if there is none."""
        row = self.lookup(pred, args)
        if row is None or row[0] is None:
            raise KeyError((pred, args))
        rule = row[0]
        clause = self.rules[rule]
        subst = {name: self.schema.decode(v, kind)
                 for (name, kind), v in zip(self.derived[pred][rule], row[1:])}
        subst.update((a.name, v) for a, v in zip(clause.head.args, args) if isinstance(a, n.Var))
        premises = [tuple(a.value if isinstance(a, n.Const) else subst[a.name] for a in atom.args)
                    for atom in clause.positives]
        return (rule, *premises)


def sql_reads(layer) -> set[str]:
    return _reads(layer)


class LayerSQL:
    """The SQL of one stratum: per predicate, the first pass's SELECTs, the per-delta ones, and the step."""

    def __init__(self, program, layer, schema: sql.Schema, proofs: bool, scope):
        self.schema = schema
        self.proofs = proofs
        self.clauses = [c for c in layer.rules if scope is None or c.head.pred in scope]
        preds = sorted({c.head.pred for c in self.clauses})
        self.once: dict[str, list[str]] = {p: [] for p in preds}
        self.per_delta: dict[str, list[tuple[str, str]]] = {p: [] for p in preds}
        self.subst: dict[str, dict[int, list]] = {p: {} for p in preds}
        self.rule_of: dict[str, int] = {}  # a variant's SELECT -> the id of its rule (the `rule` it yields)
        # Each predicate's substitution columns' types (their number is the table's width), translated once.
        types = {p: sql.subst_types([c for c in self.clauses if c.head.pred == p], schema) if proofs else []
                 for p in preds}
        self.width = {p: len(types[p]) for p in preds}
        self.empty = {}
        for pred in preds:
            cols = [f"NULL::{schema.column_type(pred, p)} AS {c}"
                    for p, c in enumerate(sql.key_columns(len(schema.kinds[pred])))]
            if proofs:
                cols += ["NULL::INTEGER AS rule", "NULL::INTEGER AS rank"] + \
                        [f"NULL::{t} AS v{i}" for i, t in enumerate(types[pred])]
            self.empty[pred] = f"SELECT {', '.join(cols)} LIMIT 0"
        for clause in self.clauses:
            pred = clause.head.pred
            w = self.width[pred]
            first = sql.translate(clause, None, schema, width=w)
            if first is not None:
                self.once[pred].append(self._select(first))
                self.rule_of[self.once[pred][-1]] = clause.id
                self.subst[pred][clause.id] = first.subst
            for i, lit in enumerate(clause.body):
                if isinstance(lit, n.Atom) and lit.pred in layer.predicates:
                    variant = sql.translate(clause, i, schema, width=w)
                    if variant is not None:
                        self.per_delta[pred].append((lit.pred, self._select(variant)))
                        self.rule_of[self.per_delta[pred][-1][1]] = clause.id
        self.recursive = self._recursive(layer, preds)

    def _recursive(self, layer, preds) -> list[str] | None:
        """The recursive SELECTs (the stratum's atom reading the CTE `r`) when the stratum can be one recursive CTE.

        That needs no proofs (a CTE keeps no provenance), one predicate, rules linear in it (at most one body
        atom of the stratum: DuckDB's working table is the last iteration's delta, which is all semi-naive
        evaluation needs then), and no arithmetic in a recursive rule (its values come from the facts, so the
        recursion ends as Python's does; a rule computing new values keeps the driven loop, which stops on
        64-bit overflow between statements).
        """
        if self.proofs or len(preds) != 1:
            return None
        selects = []
        for clause in self.clauses:
            own = [i for i, lit in enumerate(clause.body) if isinstance(lit, n.Atom) and lit.pred in layer.predicates]
            if len(own) > 1:
                return None
            if own and _computes(clause):
                return None
            if own:
                variant = sql.translate(clause, own[0], self.schema, delta_table=lambda pred: "r")
                if variant is not None:
                    selects.append(self._select(variant))
        return selects or None

    def cte(self, pred: str, base: list[str]) -> str:
        """All facts the recursion reaches from `base` (SELECTs of fact columns), as one WITH RECURSIVE."""
        cols = ", ".join(sql.key_columns(len(self.schema.kinds[pred])))
        start = " UNION ALL ".join(f"({s})" for s in base)
        step = " UNION ALL ".join(f"({s})" for s in self.recursive)
        return (f"WITH RECURSIVE r({cols}) AS (SELECT * FROM ({start}) UNION SELECT * FROM ({step})) "
                f"SELECT {cols} FROM r")

    def _select(self, variant: sql.Variant) -> str:
        if self.proofs:
            return variant.select
        # Without proofs only the fact columns are kept.
        arity = len(variant.head_kinds)
        select = variant.select
        keep = ", ".join(sql.key_columns(arity))
        return f"SELECT {keep} FROM ({select})"

    def step(self, pred: str, selects: list[str], iteration: int) -> str:
        """One iteration's new facts of `pred`: candidates not yet known, one derivation each."""
        table = self.schema.table(pred)
        cols = sql.key_columns(len(self.schema.kinds[pred]))
        known = " AND ".join(f"f.{c} = cand.{c}" for c in cols)
        union = " UNION ALL ".join(f"({s})" for s in selects)
        # An explicit ANTI JOIN on `=` (a fact's columns are never NULL), not NOT EXISTS: DuckDB plans that as a
        # null-aware join on IS NOT DISTINCT FROM, which cost about a fifth more CPU on 3 x 10^7 facts.
        unknown = f"FROM ({union}) AS cand ANTI JOIN {table} AS f ON {known}"
        if not self.proofs:
            return f"SELECT DISTINCT {', '.join(f'cand.{c}' for c in cols)} {unknown}"
        # The rank, and the rule when every variant is of one rule, are constants: added after `DISTINCT ON`, so
        # neither the anti-join's hash table nor the aggregate carries them (about a tenth less CPU on the
        # widest iterations of a 10^7-fact TC).
        rules = {self.rule_of.get(s) for s in selects}
        rule = f"{int(rules.pop())} AS rule" if len(rules) == 1 and None not in rules else None
        subst = [f"v{i}" for i in range(self.width[pred])]
        inner = ", ".join([f"cand.{c}" for c in cols] + (["cand.rule"] if rule is None else []) +
                          [f"cand.{v}" for v in subst])
        outer = ", ".join(cols + [rule or "rule", f"{int(iteration)} AS rank"] + subst)
        return f"SELECT {outer} FROM (SELECT DISTINCT ON ({', '.join(f'cand.{c}' for c in cols)}) {inner} {unknown})"


def _computes(clause) -> bool:
    """Whether the rule computes a value (arithmetic anywhere in it)."""
    def term(t) -> bool:
        return isinstance(t, (n.Binary, n.Negate))
    atoms = [clause.head] + [lit if isinstance(lit, n.Atom) else lit.atom for lit in clause.body
                             if not isinstance(lit, n.Comparison)]
    return any(term(a) for atom in atoms for a in atom.args) or \
        any(term(lit.left) or term(lit.right) for lit in clause.body if isinstance(lit, n.Comparison))


def layer_sql(program, layer, schema, proofs, scope) -> LayerSQL:
    return LayerSQL(program, layer, schema, proofs, scope)


class _Kept:
    """What a model of this engine adds to its model type: the relations of strata whose facts stayed in
    DuckDB (`store.kept`) are read there, each answer as the Python relation would give it: how many facts,
    whether one holds, its provenance, the facts a goal matches, every fact (in chunks, in crl's order for
    printing). Anything else (`relation(pred)`, a query over it) first moves the relation into Python, in
    bulk; then the model type reads it as usual. DEFERRED provenance is resolved from DuckDB on demand."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.store: _Store | None = None
        self._fetched: dict[tuple, tuple] = {}  # (pred, args) -> provenance read from a table kept in DuckDB

    def _in_duckdb(self, pred: str) -> bool:
        return self.store is not None and pred in self.store.kept

    def relation(self, pred: str):
        if self._in_duckdb(pred):
            self.store.materialize(pred)
        return super().relation(pred)

    def facts(self, pred: str) -> set[tuple]:
        return set(self.store.stream(pred)) if self._in_duckdb(pred) else super().facts(pred)

    def count(self, pred: str) -> int:
        return self.store.count(pred) if self._in_duckdb(pred) else super().count(pred)

    def relations(self) -> dict[str, set[tuple]]:
        return {pred: self.facts(pred) for pred in self._relations}

    def sorted_facts(self, pred: str):
        return _Sorted(self.store, pred) if self._in_duckdb(pred) else super().sorted_facts(pred)

    def contains(self, pred: str, args) -> bool:
        if isinstance(args, (tuple, list)) and self._in_duckdb(pred):
            args = tuple(args)
            return args in self._relations[pred].facts or self.store.lookup(pred, args) is not None
        return super().contains(pred, args)

    def provenance(self, pred: str, args):
        args = tuple(args)
        if self._in_duckdb(pred) and args not in self._relations[pred].facts:
            found = self._fetched.get((pred, args))
            if found is None:
                found = self._fetched[(pred, args)] = self.store.provenance(pred, args)
            return found
        prov = super().provenance(pred, args)
        if prov is DEFERRED:  # read once and kept aside: the fact stays DEFERRED, which ranks it (`_Deferred.rank`)
            prov = self._fetched.get((pred, args))
            if prov is None:
                prov = self._fetched[(pred, args)] = self.store.provenance(pred, args)
        return prov

    def matching(self, atom) -> list[tuple]:
        if not self._in_duckdb(atom.pred):
            return super().matching(atom)
        check_atom(self.program, atom, "goal")
        # DuckDB selects by the goal's constants; crl's matching decides on what it returns
        known = {p: t.value for p, t in enumerate(atom.args) if isinstance(t, n.Const)}
        return matching(self.program, atom, list(self.store.stream(atom.pred, known)))

    def _answer_rows(self, q):
        for atom in q.atoms():
            if self._in_duckdb(atom.pred):
                self.store.materialize(atom.pred)
        return super()._answer_rows(q)


class _Sorted:
    """The facts of a relation kept in DuckDB in crl's order, as a sized iterable read in chunks."""

    def __init__(self, store: _Store, pred: str):
        self.store, self.pred = store, pred

    def __len__(self) -> int:
        return self.store.count(self.pred)

    def __iter__(self):
        return self.store.stream(self.pred, ordered=True)


_RESOLVING: dict[type, type] = {}


def _resolving(model_type: type[Model]) -> type[Model]:
    """`model_type` reading kept relations from DuckDB and resolving DEFERRED provenance (one class per type)."""
    cls = _RESOLVING.get(model_type)
    if cls is None:
        cls = _RESOLVING[model_type] = type(model_type.__name__, (_Kept, model_type),
                                             {"__module__": model_type.__module__, "__doc__": model_type.__doc__})
    return cls


def sql_text(program: Program, *, proofs: bool = True) -> list[str]:
    """The SQL of every stratum DuckDB can take, as `crl show sql` prints it."""
    schema = sql.column_types(program)
    lines: list[str] = []
    for layer in program.strata.layers:
        why = sql.eligible(program, layer, schema)
        if why is not None:
            lines.append(f"-- stratum {layer.index}: stays in Python: {why}")
            continue
        plan = layer_sql(program, layer, schema, proofs, None)
        lines.append(f"-- stratum {layer.index}")
        for pred in sorted(plan.once):
            shown = pred if n._BARE_SYMBOL.match(pred) else "a predicate"
            lines.append(f"-- {schema.table(pred)}: {shown}/{len(schema.kinds[pred])}, columns "
                         + ", ".join(f"c{p} {k} {schema.column_type(pred, p)}" for p, k in enumerate(schema.kinds[pred])))
            if plan.once[pred]:
                lines.append("-- iteration 1 (every rule over all facts):")
                lines.append(plan.step(pred, plan.once[pred], 1) + ";")
            if plan.per_delta[pred]:
                lines.append("-- iteration i > 1 (one variant per body atom of the stratum, reading its delta _d):")
                lines.append(plan.step(pred, [s for _, s in plan.per_delta[pred]], 2).replace(" 2 AS rank",
                                                                                               " i AS rank") + ";")
        plan = layer_sql(program, layer, schema, False, None)
        if plan.recursive is not None:
            pred = next(iter(plan.once))
            table = schema.table(pred)
            cols = ", ".join(sql.key_columns(len(schema.kinds[pred])))
            lines.append("-- without proofs (--no-proofs) the stratum is linear: one recursive CTE instead of the loop:")
            lines.append(plan.cte(pred, [f"SELECT {cols} FROM {table}"] + plan.once[pred]) + ";")
    return lines


def strata_text(program: Program, engine: str) -> list[str]:
    """Per stratum, the engine it starts on and why (the `auto` rule when it is decided while running)."""
    check_engine(engine)
    schema = sql.column_types(program)
    lines = []
    for layer in program.strata.layers:
        start, why = choose(program, layer, schema, engine)
        if start == "auto":
            read = sum(len(program.facts.get(p, ())) for p in _reads(layer))
            lower = any(p in program.derived() for p in _reads(layer))
            linear = layer_sql(program, layer, schema, False, None).recursive is not None
            why = f"reads {read:,} input facts" + (" and what lower strata derive" if lower else "") + \
                  (", linear" if linear else ", not linear (no recursive CTE)") + f"; {why}"
        lines.append(f"stratum {layer.index}: {start}: {why}")
    return lines


__all__ = ["AUTO_DELTA", "AUTO_INPUT", "AUTO_RULE", "DEFERRED", "ENGINES", "available", "choose", "evaluate", "sql_text",
           "strata_text"]
