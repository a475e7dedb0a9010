"""Join plans -> Python functions: each rule variant becomes a small specialised loop nest.

Owns: generating, for a plan (joins.py), the Python source of a function that matches the
body through the relations' hash indexes and writes candidate head tuples into the head
relation's `new`, with provenance when proofs are on; and compiling it once. Each kind of
join step (`JoinStep.kind`) is written by one `_Writer` method, named in `_STEP_WRITERS`.

Why generated code: a rule interpreted term by term spends most of its time dispatching;
the generated loop is the hand-written semi-naive loop a Python programmer would write for
that one rule, so generality costs little. It is shown by `crl show joins --code`.

Invariant: no byte of user text reaches generated source. A program is untrusted input (a
file someone sent), and Python ends a line at a bare CR, so even a comment is code. Symbols
are passed in through a table the function closes over (`c0`, ...); integers are written as
`repr` of an int; a variable or predicate name is written only after it matched `_IDENT`
(strict ASCII), else a numbered stand-in; comments say the rule's number, line and column
and its shape drawn from the same table (`r3 at 4:1: p(X) <- q(X, c0)`), never its text,
its constants or its file name.

Invariant: a generated function never writes `facts` or an index; it only reads them and
writes `new`, testing `t not in facts` first (and, with proofs, writing with `setdefault`, so
that the first derivation of a tuple is the one kept).
"""

from __future__ import annotations

import dataclasses
import functools
import re
from dataclasses import dataclass

from crl.engine.joins import JoinStep, plan_rule
from crl.engine.relation import Derived, Relation
from crl.errors import EvaluationError, InternalError, ProgramError
from crl.program import arith
from crl.program.clauses import Clause
from crl.syntax import nodes as n

_PY_CMP = {"=": "==", "!=": "!=", "<": "<", "<=": "<=", ">": ">", ">=": ">="}
_INLINE = {"+": "+", "-": "-", "*": "*", "band": "&", "bor": "|", "bxor": "^"}
_HELPERS = {"/": "_div", "mod": "_mod", "bshl": "_shl", "bshr": "_shr", "*": "_mul", "+": "_add"}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z", re.ASCII)
# SyntaxErrors that are Python's own limits on nesting, not a fault in the generated code.
_PYTHON_LIMITS = ("too many nested parentheses", "too many statically nested blocks")


def _mul(a, b):
    return arith.BINARY["*"](a, b)


def _add(a, b):
    return arith.BINARY["+"](a, b)


def _ints(a, b):
    if type(a) is not int or type(b) is not int:
        raise arith.ArithmeticFault("type_error", "an ordering comparison needs two integers, got "
                                    f"{n.format_value(a)} and {n.format_value(b)}")


_RUNTIME = {"_div": arith.div, "_mod": arith.mod, "_shl": arith.shl, "_shr": arith.shr, "_mul": _mul,
            "_add": _add, "_ints": _ints, "_rows_at": Relation.rows_at}


@dataclass
class Compiled:
    """A compiled rule variant: call `run()` to evaluate it once against the current relations."""

    clause: Clause
    delta_index: int | None
    steps: list[JoinStep]
    source: str
    run: object


class _Writer:
    def __init__(self, clause: Clause, relations: dict[str, Relation], head: Relation, changing):
        self.clause = clause
        self.changing = changing  # predicates that may still grow while this code runs
        self.relations = relations
        self.head = head
        self.lines: list[str] = []
        self.prelude: list[str] = []
        self.env: dict[str, object] = dict(_RUNTIME)
        self.names: dict[tuple, str] = {}
        self.depth = 0          # number of enclosing loops
        self.indent = 2
        self.int_vars: set[str] = set()
        self.delta_source: str | None = None  # what a "delta" scan loops over, when not the relation's delta
        self.calls: list[tuple[int, str]] = []  # nested functions to call, with the indent of the call
        self.var_names: dict[str, str] = {}
        self.recipe: list[tuple] = []  # how to rebuild `env` for other relations: (env name, kind, what)
        self.twice: frozenset[int] = frozenset()  # body indexes of the lookups written twice (`_emit_twice`)
        self.bare = False       # writing the version that reads bare single tuples at those lookups
        self.bare_flags: list[str] = []  # the flags of their indexes: does it keep singles bare?

    def var(self, name: str) -> str:
        """The Python name of a rule variable: `v_X` for a strict identifier, else a numbered one."""
        if name not in self.var_names:
            self.var_names[name] = f"v_{name}" if _IDENT.match(name) else f"v{len(self.var_names)}"
        return self.var_names[name]

    def shown_var(self, name: str) -> str:
        return name if _IDENT.match(name) else self.var(name)

    def literal_note(self, lit: n.Literal, index: int) -> str:
        """A comment naming a body literal by its index and shape."""
        return f"  # #{int(index)} {_shape_literal(lit, self)}"

    def close_calls(self) -> None:
        for indent, call in reversed(self.calls):
            self.indent = indent
            self.emit(call)

    def emit(self, line: str, note: str = "") -> None:
        self.lines.append("    " * self.indent + line + note)

    def fail(self) -> str:
        return "continue" if self.depth else "return"

    def name_for(self, kind: str, obj, make) -> str:
        key = (kind, id(obj)) if kind != "const" else (kind, type(obj), obj)
        if key not in self.names:
            name = f"{kind[0]}{len(self.names)}"
            self.names[key] = name
            value = make()
            self.env[f"_{name}"] = value
            self.recipe.append((f"_{name}", "value", value))
            self.prelude.append(f"{name} = _{name}")
        return self.names[key]

    def const(self, value) -> str:
        if type(value) is int:
            return repr(value)
        return self.name_for("const", value, lambda: value)

    def facts_of(self, rel: Relation) -> str:
        return self.attr_of(rel, "facts")

    def attr_of(self, rel: Relation, attr: str) -> str:
        key = (attr, id(rel))
        if key not in self.names:
            name = f"{attr}_{len(self.names)}"
            self.names[key] = name
            self.env[f"_R{name}"] = rel
            self.recipe.append((f"_R{name}", "relation", rel.name))
            self.prelude.append(f"{name} = _R{name}.{attr}")
        return self.names[key]

    def index_of(self, rel: Relation, positions: tuple[int, ...]) -> str:
        # Asked for when the function first runs, not when it is compiled: a variant that never
        # runs (its delta stays empty) builds no index, and an index is built once, then kept.
        # The function keeps it in its globals (`_IndexSlot`): an index stays one dict for its
        # relation's life (relation.py), so a variant run once per iteration fetches it only once.
        key = ("index", id(rel), positions)
        if key not in self.names:
            name = f"idx_{len(self.names)}"
            self.names[key] = name
            positions = tuple(int(p) for p in positions)
            self.recipe.append((f"_{name}", "index", (rel.name, positions)))
            self.env[f"_{name}"] = None
            self.env[f"_{name}_bare"] = False
            self.env[f"_{name}_load"] = _IndexSlot(f"_{name}", rel, positions)
            self.prelude.append(f"{name} = _{name}")
            self.prelude.append(f"if {name} is None: {name} = _{name}_load(globals())")
        return self.names[key]

    def expr(self, term: n.Term) -> tuple[str, bool]:
        """Python source for a term, and whether it is known to be an integer."""
        if isinstance(term, n.Const):
            return self.const(term.value), type(term.value) is int
        if isinstance(term, n.Var):
            return self.var(term.name), term.name in self.int_vars
        if isinstance(term, n.Negate):
            inner, _ = self.expr(term.operand)
            return f"(-{inner})", True
        left, left_int = self.expr(term.left)
        right, right_int = self.expr(term.right)
        op = term.op
        # Python's + accepts str + str and * accepts str * int: those need the checked helper.
        safe_inline = op in _INLINE and not (op == "+" and not (left_int or right_int)) \
            and not (op == "*" and not (left_int and right_int))
        if safe_inline:
            return f"({left} {_INLINE[op]} {right})", True
        return f"{_HELPERS[op]}({left}, {right})", True

    def key(self, atom: n.Atom, positions) -> str:
        parts = [self.expr(atom.args[p])[0] for p in positions]
        return parts[0] if len(parts) == 1 else f"({', '.join(parts)},)"

    def step(self, step: JoinStep, bound: set[str], fact_var: dict[int, str]) -> None:
        """Emit the code of one join step, by the method its kind names in `_STEP_WRITERS`."""
        _STEP_WRITERS[step.kind](self, step, self.literal_note(step.literal, step.body_index), bound, fact_var)

    def member(self, step: JoinStep, note: str, bound: set[str], fact_var: dict[int, str]) -> None:
        # p(a, B) with B bound: one membership test.
        lit = step.literal
        f = fact_var[step.body_index] = f"f{int(step.body_index)}"
        self.emit(f"{f} = {self.tuple_of(lit.args)}", note)
        self.emit(f"if {f} not in {self.facts_of(self.relations[lit.pred])}: {self.fail()}")

    def scan(self, step: JoinStep, note: str, bound: set[str], fact_var: dict[int, str]) -> None:
        # p(X, Y): a loop over the delta, an index bucket on the bound positions, or every fact.
        lit = step.literal
        rel = self.relations[lit.pred]
        f = fact_var[step.body_index] = f"f{int(step.body_index)}"
        if step.source == "delta":
            source = self.delta_source or self.attr_of(rel, "delta")
        elif step.bound:
            # A key with no tuple (most lookups of a search) skips the loop without entering it. A key
            # with one may have it bare, not in a bucket (relation.py), except in the version written
            # for indexes that keep none bare (`_emit_twice`).
            self.emit(f"b{f} = {self.index_of(rel, step.bound)}.get({self.key(lit, step.bound)})", note)
            self.emit(f"if b{f} is None: {self.fail()}")
            plain = step.body_index in self.twice and not self.bare
            source, note = f"b{f}" if plain else f"(b{f},) if type(b{f}) is not dict else b{f}", ""
        else:
            source = self.facts_of(rel)
        self.emit(f"for {f} in {source}:", note)
        self.indent += 1
        self.depth += 1
        self.bind_fields(step, f, bound)

    def lookup_twice(self, step: JoinStep, bound: set[str], fact_var: dict[int, str], rest) -> None:
        """One of the plan's last index lookups (`_emit_twice`), then `rest(bound, fact_var)` (the steps
        after it and the head): once on a key's one tuple, without a loop, and once in a loop over a
        bucket of several.

        A search's lookups mostly find one tuple (the cell a move reaches), and entering a loop for
        one tuple costs about a third of such a lookup's work (measured in instructions)."""
        lit = step.literal
        f = f"f{int(step.body_index)}"
        index = self.index_of(self.relations[lit.pred], step.bound)
        if f"_{index}_bare" not in self.bare_flags:
            self.bare_flags.append(f"_{index}_bare")
        self.emit(f"b{f} = {index}.get({self.key(lit, step.bound)})", self.literal_note(lit, step.body_index))
        self.emit(f"if b{f} is None: {self.fail()}")
        self.emit(f"if type(b{f}) is not dict:  # the key's one tuple")
        indent, depth, int_vars = self.indent, self.depth, set(self.int_vars)
        self.indent += 1
        one_bound, one_facts = set(bound), {**fact_var, step.body_index: f"b{f}"}
        self.bind_fields(step, f"b{f}", one_bound)
        rest(one_bound, one_facts)
        self.indent, self.depth, self.int_vars = indent, depth, int_vars
        self.emit("else:")
        self.indent += 1
        fact_var[step.body_index] = f
        self.emit(f"for {f} in b{f}:")
        self.indent += 1
        self.depth += 1
        self.bind_fields(step, f, bound)
        rest(bound, fact_var)

    def bind_fields(self, step: JoinStep, f: str, bound: set[str]) -> None:
        """Test and bind the arguments of the tuple named `f` that the lookup did not fix."""
        lit = step.literal
        fresh = [a for a in lit.args]
        simple = all(isinstance(a, n.Var) and a.name not in bound for a in fresh) and \
            len({a.name for a in fresh}) == len(fresh) and fresh
        if simple:
            self.emit(f"{', '.join(self.var(a.name) for a in fresh)}, = {f}")
            bound.update(a.name for a in fresh)
            return
        # The tests on constants and on variables bound before come first, so that a fact failing one
        # binds nothing: a scan of 5 million facts for `edge(X, 1)` spends a tenth of its time binding X.
        before = set(bound)
        for p, arg in enumerate(lit.args):
            if step.source == "facts" and p in step.bound:
                continue  # guaranteed by the index lookup
            if isinstance(arg, n.Const) or arg.name in before:
                self.emit(f"if {f}[{p}] != {self.expr(arg)[0]}: {self.fail()}")
        for p, arg in enumerate(lit.args):
            if isinstance(arg, n.Const) or arg.name in before:
                continue
            if arg.name in bound:  # a variable this atom repeats: p(X, X)
                self.emit(f"if {f}[{p}] != {self.expr(arg)[0]}: {self.fail()}")
            else:
                self.emit(f"{self.var(arg.name)} = {f}[{p}]")
                bound.add(arg.name)

    def absent(self, step: JoinStep, note: str, bound: set[str], fact_var: dict[int, str]) -> None:
        # not p(X, _): a membership test, an index lookup on the bound positions, or emptiness.
        atom = step.literal.atom
        rel = self.relations[atom.pred]
        repeats = _repeated_existentials(atom, self.clause.existential)
        if not rel.facts and atom.pred not in self.changing:
            self.emit("pass", note + ": always true, its relation is complete and empty")
        elif repeats:
            # `not s(X, P, P)`: no fact of the bucket has equal values where P repeats.
            source = f"_rows_at({self.index_of(rel, step.bound)}.get({self.key(atom, step.bound)}))" \
                if step.bound else self.facts_of(rel)
            test = " and ".join(f"t[{p}] == t[{q}]" for p, q in repeats)
            self.emit(f"if any({test} for t in {source}): {self.fail()}", note)
        elif len(step.bound) == atom.arity:
            self.emit(f"if {self.tuple_of(atom.args)} in {self.facts_of(rel)}: {self.fail()}", note)
        elif step.bound:
            self.emit(f"if {self.key(atom, step.bound)} in {self.index_of(rel, step.bound)}: {self.fail()}", note)
        else:
            self.emit(f"if {self.facts_of(rel)}: {self.fail()}", note)

    def bind(self, step: JoinStep, note: str, bound: set[str], fact_var: dict[int, str]) -> None:
        # X = expr, X unbound: an assignment.
        lit = step.literal
        target_is_left = isinstance(lit.left, n.Var) and lit.left.name == step.target
        code, is_int = self.expr(lit.right if target_is_left else lit.left)
        self.emit(f"{self.var(step.target)} = {code}", note)
        bound.add(step.target)
        if is_int:
            self.int_vars.add(step.target)

    def solve(self, step: JoinStep, note: str, bound: set[str], fact_var: dict[int, str]) -> None:
        # K = X + e with K and e bound: X = K - e.
        # The equation can only hold for an integer: a symbol on the known side means no match.
        known, known_int = self.expr(step.known)
        if not known_int:
            self.emit(f"if type({known}) is not int: {self.fail()}", note)
            note = ""
        self.emit(f"{self.var(step.target)} = {self.expr(step.solved)[0]}", note)
        bound.add(step.target)
        self.int_vars.add(step.target)

    def test(self, step: JoinStep, note: str, bound: set[str], fact_var: dict[int, str]) -> None:
        # X < Y + 1 with everything bound: a check.
        lit = step.literal
        left, left_int = self.expr(lit.left)
        right, right_int = self.expr(lit.right)
        if lit.op not in ("=", "!=") and not (left_int or right_int):
            self.emit(f"_ints({left}, {right})", note)
            note = ""
        self.emit(f"if not ({left} {_PY_CMP[lit.op]} {right}): {self.fail()}", note)

    def tuple_of(self, args) -> str:
        parts = [self.expr(a)[0] for a in args]
        if not parts:
            return "()"
        return f"({', '.join(parts)},)"


# One writer per join step kind (crl/engine/joins.py lists the kinds).
_STEP_WRITERS = {"scan": _Writer.scan, "member": _Writer.member, "absent": _Writer.absent,
                 "bind": _Writer.bind, "solve": _Writer.solve, "test": _Writer.test}


def compile_variant(clause: Clause, delta_index: int | None, relations: dict[str, Relation],
                    head: Relation, proofs: bool, changing=frozenset(), clock=None) -> Compiled:
    """Compile the variant of `clause` whose atom `delta_index` reads the delta (None: every atom reads facts).

    `clock`: with proofs, a one-element list holding the current iteration; provenance is then
    recorded compactly, as one `Derived(rule id, iteration)` per run shared by every tuple written.

    `changing`: the predicates evaluated together with this rule; every other relation is
    complete, so a negation of an empty one is dropped and an atom over an empty one means
    the variant can never fire (as does, in the first pass, an atom over any empty relation).
    """
    shared = relations.get(clause.head.pred) is head
    if shared:
        key = (id(clause), delta_index, proofs, clock is not None, frozenset(changing),
               tuple(not relations[lit.pred].facts if lit.pred in relations else None for lit in _atoms(clause)))
        made = _VARIANTS.get(key)
        if made is not None and made[0] is clause:
            return _rebind(made, relations, clock)
    compiled, recipe = _compile_variant(clause, delta_index, relations, head, proofs, changing, clock)
    if shared:
        if len(_VARIANTS) >= _MAX_VARIANTS:
            _VARIANTS.clear()
        _VARIANTS[key] = (clause, compiled, recipe)
    return compiled


# Compiled variants by rule and by what their code depends on (which relations are empty, which
# still grow): programs that share their rules, such as the possible worlds of one program
# (crl/program/worlds.py), evaluate them with code generated once, rebound to their own relations.
_VARIANTS: dict = {}
_MAX_VARIANTS = 8192


def _atoms(clause: Clause):
    for lit in clause.body:
        if isinstance(lit, n.Atom):
            yield lit
        elif isinstance(lit, n.Negation):
            yield lit.atom


def _rebind(made, relations: dict[str, Relation], clock) -> Compiled:
    clause, compiled, recipe = made
    if compiled.run is _never:
        return compiled
    env = dict(_RUNTIME)
    for name, kind, what in recipe:
        if kind == "value":
            env[name] = what
        elif kind == "relation":
            env[name] = relations[what]
        elif kind == "clock":
            env[name] = clock
        else:
            pred, positions = what
            env[name] = None
            env[f"{name}_bare"] = False
            env[f"{name}_load"] = _IndexSlot(name, relations[pred], positions)
    env["arith"] = arith
    env["_fault"] = lambda fault: _evaluation_error(clause, fault)
    exec(_code(compiled.source, f"<crl rule r{int(clause.id)}>"), env)
    return Compiled(clause, compiled.delta_index, compiled.steps, compiled.source, env["run"])


def _compile_variant(clause: Clause, delta_index: int | None, relations: dict[str, Relation],
                     head: Relation, proofs: bool, changing, clock) -> tuple[Compiled, list]:
    steps = plan_rule(clause, delta_index)
    w = _Writer(clause, relations, head, changing)
    # An atom over an empty relation that stays empty while this code runs means the variant
    # never fires: a complete relation, or any relation in the first pass (which writes only
    # `new`). Compiling nothing also builds none of its indexes, which would be kept up to date
    # for every later tuple: the first pass of a recursive rule would otherwise index its own
    # relation for no later use.
    dead = [step.literal for step in steps if step.kind in ("scan", "member")
            and not relations[step.literal.pred].facts
            and (step.literal.pred not in changing or delta_index is None)]
    if dead:
        index = clause.body.index(dead[0])
        source = f"# {_shape(clause, w)}: never fires, body atom #{index} is over a complete, empty relation\n"
        return Compiled(clause, delta_index, steps, source, _never), []
    target_facts = w.facts_of(head)
    target_new = w.attr_of(head, "new")
    if proofs and clock is not None:
        w.env["_Derived"], w.env["_clock"] = Derived, clock
        w.recipe += [("_Derived", "value", Derived), ("_clock", "clock", None)]
        w.prelude.append(f"mark = _Derived({int(clause.id)}, _clock[0])")

    def write_head(fact_var: dict[int, str]) -> None:
        w.emit(f"t = {w.tuple_of(clause.head.args)}")
        if proofs and clock is not None:
            w.emit(f"if t not in {target_facts}: {target_new}.setdefault(t, mark)")
        elif proofs:
            w.emit(f"if t not in {target_facts}: {target_new}.setdefault(t, {_provenance(clause, fact_var)})")
        else:
            w.emit(f"if t not in {target_facts}: {target_new}[t] = None")

    _emit_twice(w, steps, set(), write_head)
    w.close_calls()
    variant = "all facts" if delta_index is None else f"delta of body atom {int(delta_index) + 1}"
    source, run = _finish(w, variant, "run()")
    return Compiled(clause, delta_index, steps, source, run), w.recipe


def compile_probe(clause: Clause, along, relations: dict[str, Relation]) -> Compiled:
    """Compile `run(given, out)`, which appends `(head tuple, provenance)` to `out` for every match.

    `along` None: every match of the body against the relations' facts (`given` is ignored).
    `along` a body index: `given` holds tuples of that literal's atom (a negated atom is read as
    if it were positive), and each match binds the literal to one of them, the rest of the body
    being read from the relations' facts: the derivations a fact takes part in (or, for a
    negated literal, the derivations its absence allowed). `along` None: `given` holds head
    tuples, and every derivation of each one is listed (`along` "head"). Incremental maintenance (maintain.py)
    runs these on a handful of tuples at a time; every relation may change between calls, so
    nothing is dropped for being empty now.

    Probes are cached like variants: programs that share their rules (the possible worlds of one
    program) probe them with code generated once, rebound to their own relations.
    """
    key = (id(clause), along, "probe", frozenset(relations))
    made = _VARIANTS.get(key)
    if made is not None and made[0] is clause:
        return _rebind(made, relations, None)
    compiled, recipe = _compile_probe(clause, along, relations)
    if len(_VARIANTS) >= _MAX_VARIANTS:
        _VARIANTS.clear()
    _VARIANTS[key] = (clause, compiled, recipe)
    return compiled


def _compile_probe(clause: Clause, along, relations: dict[str, Relation]) -> tuple[Compiled, list]:
    if along == "head":
        head_vars = [a.name for a in clause.head.args if isinstance(a, n.Var)]
        steps = plan_rule(clause, None, prebound=head_vars)
    elif along is None:
        steps = plan_rule(clause, None, once=False)
    else:
        lit = clause.body[along]
        planned = clause
        if isinstance(lit, n.Negation):
            # The negated atom is matched against the given tuples, then the negation itself is
            # still tested: `not q(_, 0)` given q(a, 0) holds only if no q(_, 0) is left at all.
            # The atom's existential variables get names of their own, so that the negation's stay free
            # (one name per variable, so that a repeated one still forces equal positions).
            first: dict[str, int] = {}
            args = tuple(n.Var(f"_given{first.setdefault(a.name, k)}")
                         if isinstance(a, n.Var) and a.name in clause.existential else a
                         for k, a in enumerate(lit.atom.args))
            body = list(clause.body)
            body[along] = n.Atom(lit.atom.pred, args, lit.atom.span)
            planned = dataclasses.replace(clause, body=tuple(body) + (lit,))
        steps = plan_rule(planned, along)
    w = _Writer(clause, relations, None, frozenset(relations))
    w.delta_source = "given"
    bound: set[str] = set()
    if along == "head":
        w.emit("for h in given:")
        w.indent += 1
        w.depth += 1
        for p, arg in enumerate(clause.head.args):
            if isinstance(arg, n.Var) and arg.name not in bound:
                w.emit(f"{w.var(arg.name)} = h[{p}]")
                bound.add(arg.name)

    def write_match(fact_var: dict[int, str]) -> None:
        w.emit(f"t = {w.tuple_of(clause.head.args)}")
        if along == "head":
            w.emit(f"if t != h: {w.fail()}")
        w.emit(f"out.append((t, {_provenance(clause, fact_var)}))")

    _emit_steps(w, steps, bound, {}, write_match)
    w.close_calls()
    variant = "derivations of given head tuples" if along == "head" else "all matches" if along is None \
        else f"given tuples of body literal {int(along) + 1}"
    source, run = _finish(w, variant, "run(given, out)")
    return Compiled(clause, along, steps, source, run), w.recipe


def _emit_twice(w: _Writer, steps: list[JoinStep], bound: set[str], tail) -> None:
    """Emit the steps and `tail` (what a match writes) in two versions, if the plan has index lookups.

    Its last `_MAX_TWICE` lookups are then each written twice in the first version
    (`_Writer.lookup_twice`): once for a key that holds one tuple bare, without a loop, and once in
    a loop over a bucket of several, the steps after it written in both (at most 2 ** _MAX_TWICE
    copies of the plan's end). That version runs when one of their indexes keeps singles bare
    (relation.py: a map's cells, a search's states); the second, with plain loops there, when none
    does (a graph's edges), which then pays nothing for telling the two forms apart. Lookups before
    those read either form through one loop header (`scan`). A plan long enough to need nested
    functions gets one version only.
    """
    lookups = [step.body_index for step in steps if step.kind == "scan" and step.source == "facts" and step.bound]
    if not lookups or w.depth + len(steps) >= _MAX_LOOPS:
        _emit_steps(w, steps, bound, {}, tail)
        return
    w.twice = frozenset(lookups[-_MAX_TWICE:])
    indent, depth, int_vars = w.indent, w.depth, set(w.int_vars)
    w.emit("if bare:")
    w.indent, w.bare = indent + 1, True
    _emit_steps(w, steps, set(bound), {}, tail)
    w.indent, w.depth, w.int_vars, w.bare = indent, depth, int_vars, False
    w.emit("else:")
    w.indent += 1
    _emit_steps(w, steps, bound, {}, tail)
    w.prelude.append(f"bare = {' or '.join(w.bare_flags) or 'False'}")


def _emit_steps(w: _Writer, steps: list[JoinStep], bound: set[str], fact_var: dict[int, str], tail) -> None:
    """Emit the steps, then `tail(fact_var)`, where every step matched (lookups: `_emit_twice`)."""
    for k, step in enumerate(steps):
        if step.kind == "scan" and w.depth >= _MAX_LOOPS:
            # Python allows 20 nested blocks: the rest of a long body goes into a nested function,
            # called with what is bound so far; its own loops nest from zero again.
            params = ", ".join([w.var(v) for v in sorted(bound)] + sorted(fact_var.values()))
            name = f"_part{len(w.calls)}"
            w.emit(f"def {name}({params}):")
            w.calls.append((w.indent, f"{name}({params})"))
            w.indent += 1
            w.depth = 0
        if w.bare and step.body_index in w.twice:
            w.lookup_twice(step, bound, fact_var, lambda bound, fact_var: _emit_steps(
                w, steps[k + 1:], bound, fact_var, tail))
            return
        w.step(step, bound, fact_var)
    tail(fact_var)


def compile_step(runs: list[tuple]) -> object:
    """One function that runs, in their order, the variants of a layer whose deltas call for it this iteration.

    `runs`: (the relation whose delta the variant reads, the relations that must each hold a tuple
    older than their delta for it to run, its function), as crl/engine/evaluate.py's `_delta_runs`
    makes them. The tests are those evaluate.py would make before each call, written inline: a deep
    layer with a tiny delta (the planner's search, a long chain) runs thousands of iterations whose
    own work is a handful of tuples, so what each iteration costs besides its rules is what counts.
    The source holds only numbers and names made here (relations and functions are passed in a table).
    """
    env: dict[str, object] = {}
    names: dict[int, str] = {}

    def rel_name(rel: Relation) -> str:
        if id(rel) not in names:
            names[id(rel)] = f"r{len(names)}"
            env[f"_{names[id(rel)]}"] = rel
        return names[id(rel)]

    lines = []
    for k, (rel, earlier, run) in enumerate(runs):
        env[f"_run{k}"] = run
        tests = [f"{rel_name(rel)}.delta"] + [f"len({rel_name(r)}.facts) != len({rel_name(r)}.delta)" for r in earlier]
        lines.append(f"    if {' and '.join(tests)}: _run{k}()")
    prelude = [f"    {name} = _{name}" for name in names.values()]
    source = "\n".join(["def step():"] + prelude + (lines or ["    pass"])) + "\n"
    exec(_code(source, "<crl layer step>"), env)
    return env["step"]


def _repeated_existentials(atom: n.Atom, existential: frozenset[str]) -> list[tuple[int, int]]:
    """Pairs of positions of `atom` that hold one existential variable: (first position, a later one)."""
    first: dict[str, int] = {}
    pairs = []
    for p, arg in enumerate(atom.args):
        if isinstance(arg, n.Var) and arg.name in existential:
            if arg.name in first:
                pairs.append((first[arg.name], p))
            first.setdefault(arg.name, p)
    return pairs


def _provenance(clause: Clause, fact_var: dict[int, str]) -> str:
    premises = [fact_var[i] for i, lit in enumerate(clause.body) if isinstance(lit, n.Atom)]
    return f"({int(clause.id)}, {', '.join(premises)},)" if premises else f"({int(clause.id)},)"


def _finish(w: _Writer, variant: str, signature: str):
    """The generated function's source and the function, compiled."""
    clause = w.clause
    header = [f"# {_shape(clause, w)}  ({variant})", f"def {signature}:"]
    # `new` is rebound by Relation.advance, so it is read at each call, like every other container.
    body = ["    " + line for line in w.prelude] + ["    try:"] + w.lines + [
        "    except TypeError as exc:",
        "        raise _fault(arith.ArithmeticFault('type_error', 'arithmetic on a symbol')) from None",
        "    except arith.ArithmeticFault as fault:",
        "        raise _fault(fault) from None",
    ]
    source = "\n".join(header + body) + "\n"
    env = dict(w.env)
    env["arith"] = arith
    env["_fault"] = lambda fault: _evaluation_error(clause, fault)
    try:
        exec(_code(source, f"<crl rule r{int(clause.id)}>"), env)
    except (SyntaxError, RecursionError, MemoryError) as exc:
        if isinstance(exc, SyntaxError) and exc.msg not in _PYTHON_LIMITS:
            raise _internal(clause, exc) from exc
        raise ProgramError(f"the rule is nested too deeply for crl to compile ({exc.msg if isinstance(exc, SyntaxError) else exc})",
                           clause.span, code="too_complex",
                           hint="split long expressions into several equations, e.g. Y = X * X, Z = Y * Y") from None
    except Exception as exc:
        raise _internal(clause, exc) from exc
    return source, env["run"]


def _internal(clause: Clause, exc: Exception) -> InternalError:
    return InternalError(f"crl could not compile the code it generated for this rule ({type(exc).__name__}: {exc}); "
                         "this is a bug in crl, please report it", clause.span,
                         hint="please report it with the rule; rewriting the rule may avoid the fault meanwhile")


def _shape(clause: Clause, w: _Writer) -> str:
    """The rule as a comment may show it: number, line:col, and its structure with safe names only."""
    where = f" at {int(clause.span.line)}:{int(clause.span.col)}" if clause.span is not None else ""
    head = _shape_atom(clause.head, w, "head")
    if not clause.body:
        return f"r{int(clause.id)}{where}: {head}"
    body = ", ".join(_shape_literal(lit, w) for lit in clause.body)
    return f"r{int(clause.id)}{where}: {head} <- {body}"


def _shape_literal(lit: n.Literal, w: _Writer) -> str:
    if isinstance(lit, n.Atom):
        return _shape_atom(lit, w, "atom")
    if isinstance(lit, n.Negation):
        return "not " + _shape_atom(lit.atom, w, "atom")
    op = lit.op if lit.op in _PY_CMP else "?"
    return f"{_shape_term(lit.left, w, top=True)} {op} {_shape_term(lit.right, w, top=True)}"


def _shape_atom(atom: n.Atom, w: _Writer, stand_in: str) -> str:
    pred = atom.pred if _IDENT.match(atom.pred) else stand_in
    if not atom.args:
        return pred
    return f"{pred}({', '.join(_shape_term(a, w) for a in atom.args)})"


def _shape_term(term: n.Term, w: _Writer, top: bool = False) -> str:
    """A term in a comment: variables by name, integers by value, symbols by their table name."""
    if isinstance(term, n.Const):
        return w.const(term.value)
    if isinstance(term, n.Var):
        return w.shown_var(term.name)
    if isinstance(term, n.Negate):
        return f"-({_shape_term(term.operand, w)})"
    op = term.op if term.op in n.PRECEDENCE else "?"
    shown = f"{_shape_term(term.left, w)} {op} {_shape_term(term.right, w)}"
    return shown if top else f"({shown})"


_MAX_LOOPS = 12  # loops nested in one generated function before the rest moves into a nested one
_MAX_TWICE = 3  # lookups written twice (one tuple, a bucket), the last ones of a plan (`_emit_twice`)


def _never() -> None:
    return None


class _IndexSlot:
    """Fetches a generated function's index the first time the function runs, and keeps it in the
    function's globals under `name`, so later runs read it there."""

    __slots__ = ("name", "relation", "positions")

    def __init__(self, name: str, relation: Relation, positions: tuple[int, ...]):
        self.name, self.relation, self.positions = name, relation, positions

    def __call__(self, env: dict) -> dict:
        index = env[self.name] = self.relation.index(self.positions)
        env[f"{self.name}_bare"] = self.relation.keeps_bare(self.positions)
        return index


@functools.lru_cache(maxsize=4096)
def _code(source: str, filename: str):
    """Compiled code, shared by every evaluation of the same rule variant (the source names no objects)."""
    return compile(source, filename, "exec")


def _evaluation_error(clause: Clause, fault: arith.ArithmeticFault) -> EvaluationError:
    message = fault.message
    hints = {"type_error": "arithmetic and < <= > >= need integers; check which values reach this rule",
             "division_by_zero": "guard the divisor, e.g. add Y != 0 before the division",
             "arithmetic_error": "keep shift counts within 0..63"}
    return EvaluationError(f"{message}, in the rule {clause.text or clause}", clause.span, code=fault.code,
                           hint=hints.get(fault.code, ""))
