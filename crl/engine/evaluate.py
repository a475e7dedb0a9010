"""Semi-naive evaluation, layer by layer, with provenance recorded at insert time.

Owns: `evaluate(program) -> Model`. Per layer (crl/program/strata.py), every rule runs once
against all facts; then, until no relation of the layer changes, each rule runs once per
body atom of the layer, that atom reading only the previous iteration's new tuples (the delta)
and the others the full relations.

Why the first derivation is a proof of minimal height: in iteration i a rule only fires with
at least one premise first derived in iteration i-1 (or, in iteration 1, with premises from
lower layers and input facts), so a tuple first appears in the iteration equal to the height
of its shortest derivation within its layer, and `Relation` keeps the first provenance
written. No Python recursion depends on the data: everything here is loops, run with the
cyclic garbage collector paused (crl/collector.py).

Does not own: the relations' life cycle (relation.py), the generated joins (compile.py), nor
keeping a model up to date as its facts change (maintain.py).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from crl import collector
from crl.engine.compile import Compiled, _never, compile_step, compile_variant
from crl.engine.model import Model
from crl.engine.relation import Derived, Relation
from crl.errors import EvaluationError, UsageError
from crl.program import Program
from crl.program.arith import INT_LIMIT, MAX_DIGITS
from crl.program.clauses import Clause
from crl.syntax import nodes as n


@dataclass
class LayerStats:
    index: int
    iterations: int = 0
    derived: int = 0
    seconds: float = 0.0


@dataclass
class Stats:
    layers: list[LayerStats] = field(default_factory=list)
    seconds: float = 0.0
    stopped_early: bool = False


def make_relations(program: Program) -> dict[str, Relation]:
    relations = {pred: Relation(pred, arity) for pred, (arity, _) in program.arities.items()}
    derived = program.derived()
    for pred, rows in program.facts.items():
        relations[pred].add_inputs(rows, share=pred not in derived)
    return relations


def compile_layer(program: Program, layer, relations: dict[str, Relation], proofs: bool, scope=None, clock=None):
    """The compiled variants of a layer: those run once, and those run on each delta (`clock`: compile_variant)."""
    once: list[Compiled] = []
    per_delta: list[tuple[Relation, Compiled]] = []
    for clause in layer.rules:
        if scope is not None and clause.head.pred not in scope:
            continue
        head = relations[clause.head.pred]
        changing = layer.predicates
        once.append(compile_variant(clause, None, relations, head, proofs, changing, clock))
        for i, lit in enumerate(clause.body):
            if isinstance(lit, n.Atom) and lit.pred in layer.predicates:
                compiled = compile_variant(clause, i, relations, head, proofs, changing, clock)
                if compiled.run is not _never:
                    per_delta.append((relations[lit.pred], compiled))
    return once, per_delta


def evaluate(program: Program, *, proofs: bool = True, stop_when: str | None = None, goals=None,
             history=(), model_type: type[Model] = Model, keep: dict[str, set] | None = None) -> Model:
    """The model of `program` (its perfect model), with provenance unless `proofs=False`.

    `stop_when`: a predicate name; evaluation stops after the first iteration that derives a
    fact of it (the model is then partial, `model.complete` is False). The planner uses this:
    semi-naive iteration over states is a breadth-first search.
    `goals`: predicate names; only the rules these depend on are evaluated (other derived
    relations stay empty, and `model.scope` says which were computed).
    `history`: predicate names whose per-iteration deltas are kept in `model.history` (the
    facts each iteration first derived, with their provenance): incremental maintenance
    (maintain.py) reads every fact's rank off them.
    `keep`: predicate -> the only tuples of it to derive; any other is dropped before it enters the
    delta (goal-directed proofs, crl/program/magic.py: a kept fact's premises are all kept, so its
    rank and recorded derivation are those of the full model).

    >>> from crl.program import Program
    >>> model = evaluate(Program.from_text("e(1,2). e(2,3). p(X,Y) :- e(X,Y). p(X,Z) :- p(X,Y), e(Y,Z)."))
    >>> sorted(model.facts("p"))
    [(1, 2), (1, 3), (2, 3)]
    """
    with collector.paused(keep=True):  # the model lives on: frozen in the crl command (crl/collector.py)
        return _evaluate(program, proofs, stop_when, goals, set(history), model_type, keep or {})


def _evaluate(program: Program, proofs: bool, stop_when, goals, kept: set[str], model_type, keep) -> Model:
    started = time.perf_counter()
    relations = make_relations(program)
    history: dict[str, list[dict]] = {}
    stats = Stats()
    complete = True
    scope = program.strata.cone(goals) if goals is not None else None
    # Provenance as one Derived(rule, iteration) per rule run, premises found when a proof asks
    # (Model.provenance); in full when the deltas are kept for incremental maintenance, which
    # reads and replaces premises, and for a model type that asks for them (`records_premises`:
    # the planner's, whose proof has a step per iteration, each found again by matching its rule).
    clock = [1] if proofs and not kept and not model_type.records_premises else None
    if stop_when is not None and stop_when not in program.derived():
        raise UsageError(f"stop_when={stop_when!r} is not derived by any rule of the program",
                         hint="evaluation can stop at a predicate that rules derive, e.g. a goal")
    if stop_when is not None and scope is not None and stop_when not in scope:
        raise UsageError(f"stop_when={stop_when!r} is outside the goals evaluated", hint="add it to goals")
    for layer in program.strata.layers:
        if scope is not None and not (layer.predicates & scope):
            continue
        t0 = time.perf_counter()
        layer_stats = LayerStats(layer.index)
        stats.layers.append(layer_stats)
        once, per_delta = compile_layer(program, layer, relations, proofs, scope, clock)
        mine = [relations[p] for p in sorted(layer.predicates) if scope is None or p in scope]
        growing = _growing(layer.rules, {rel.name for rel in mine})
        recorded = [rel for rel in mine if rel.name in kept]
        filtered = [(rel, keep[rel.name]) for rel in mine if rel.name in keep]
        before = sum(len(r) for r in mine)
        if clock is not None:
            clock[0] = 1
        for compiled in once:
            compiled.run()
        iteration = 1
        _drop_unkept(filtered)
        changed = _advance(mine)
        _check_sizes(growing, relations)
        for rel in recorded:
            history.setdefault(rel.name, []).append(rel.delta)
        stops_here = stop_when in layer.predicates
        step = compile_step(_delta_runs(per_delta, layer.predicates, relations))
        stop = relations[stop_when] if stops_here else None
        while changed:
            if stop is not None and stop.facts:
                complete = False
                break
            iteration += 1
            if clock is not None:
                clock[0] = iteration
            step()
            _drop_unkept(filtered)
            changed = _advance(mine)
            if growing:
                _check_sizes(growing, relations)
            for rel in recorded:
                history.setdefault(rel.name, []).append(rel.delta)
        layer_stats.iterations = iteration
        layer_stats.derived = sum(len(r) for r in mine) - before
        layer_stats.seconds = time.perf_counter() - t0
        if not complete:
            break
    stats.seconds = time.perf_counter() - started
    stats.stopped_early = not complete
    model = model_type(program, relations, proofs=proofs, complete=complete, stats=stats)
    model.scope = frozenset(scope) if scope is not None else None
    model.history = history
    return model


def _delta_runs(per_delta, layer_predicates, relations: dict[str, Relation]) -> list[tuple]:
    """Each variant run on a delta as (its delta's relation, the relations of its body atoms of the
    layer before the delta's atom, its function).

    A variant whose delta is atom i only needs the matches where every earlier atom of the layer
    reads an old tuple, one of an iteration before the last: a match with a delta tuple at an
    earlier atom j is also a match of variant j, which reads the same facts, runs before it in
    the same iteration (variants run rule by rule, atom by atom) and so writes it first. So when
    such an earlier relation has no old tuple yet (all its facts are its delta), every match of
    the variant was found already, and it is skipped: the planner's `effect` delta meeting the
    one start state, which the `at` delta has just joined with every `effect`. Those tests are
    made inline by the layer's step function (compile.py's `compile_step`).
    """
    runs = []
    for rel, compiled in per_delta:
        atoms = compiled.clause.body[:compiled.delta_index]
        earlier = tuple(relations[lit.pred] for lit in atoms
                        if isinstance(lit, n.Atom) and lit.pred in layer_predicates)
        runs.append((rel, earlier, compiled.run))
    return runs


def _growing(rules, evaluated: set[str]) -> dict[str, list[Clause]]:
    """The rules, by head, whose arithmetic can outgrow the integers a proof carries (MAX_DIGITS)
    within a few thousand iterations: a product, a shift, or a sum or difference of two variables.
    A constant step (`Y = X + 1`) would need 10**4300 iterations, so such rules are not checked,
    and the planner's dynamics cost nothing here."""
    out: dict[str, list[Clause]] = {}
    for clause in rules:
        if clause.head.pred in evaluated and any(_grows(term) for term in _terms(clause)):
            out.setdefault(clause.head.pred, []).append(clause)
    return out


def _terms(clause: Clause):
    yield from clause.head.args
    for lit in clause.body:
        if isinstance(lit, n.Comparison):
            yield lit.left
            yield lit.right


def _grows(term) -> bool:
    if isinstance(term, n.Negate):
        return _grows(term.operand)
    if not isinstance(term, n.Binary):
        return False
    if term.op in ("*", "bshl") or term.op in ("+", "-") and n.variables(term.left) and n.variables(term.right):
        return True
    return _grows(term.left) or _grows(term.right)


def _check_sizes(growing: dict[str, list[Clause]], relations: dict[str, Relation]) -> None:
    """Stop at the first derived integer of more than MAX_DIGITS digits: no proof could carry it
    (docs/proof-format.md), so evaluation refuses it at the rule, with the fact's other arguments."""
    for pred, clauses in growing.items():
        delta = relations[pred].delta
        for row in delta:
            for value in row:
                if type(value) is int and not -INT_LIMIT < value < INT_LIMIT:
                    provenance = delta[row]
                    rule = provenance.rule if isinstance(provenance, Derived) else provenance[0] if provenance else None
                    clause = next((c for c in clauses if c.id == rule), clauses[0])
                    shown = ", ".join(f"<an integer of more than {MAX_DIGITS} digits>"
                                      if type(v) is int and not -INT_LIMIT < v < INT_LIMIT else n.format_value(v)
                                      for v in row)
                    raise EvaluationError(f"the rule derives {pred}({shown}), an integer larger than a proof can "
                                          f"carry, in the rule {clause.text or clause}", clause.span,
                                          code="integer_too_large",
                                          hint=f"integers have at most {MAX_DIGITS} digits (docs/language.md); "
                                               "bound the recursion, e.g. with a counter and X < N")


def _drop_unkept(filtered: list[tuple[Relation, set]]) -> None:
    """Drop each new tuple not in its relation's kept set, before `advance` makes it the delta."""
    for rel, allowed in filtered:
        new = rel.new
        if new:
            for row in [row for row in new if row not in allowed]:
                del new[row]


def _advance(relations: list[Relation]) -> bool:
    changed = False
    for rel in relations:
        if (rel.new or rel.delta) and rel.advance():  # a relation with neither has nothing to move
            changed = True
    return changed
