"""Goal chaining: plans through ordered subgoals, and the chain of subgoals behind a plan.

Owns:
- `plan_via(program, subgoals)`: the paper's Gamma0 |- G1 -> Gamma1 |- G2 -> ... -> Gamma_n |- G
  for gridworlds. Each segment is an optimal plan from the state the previous one left to
  a state satisfying its subgoal; the whole is one derivation, built from one lemma per
  subgoal, that checks with `crl check`.
- `explain(plan)`: which keys the plan must hold before which doors, in the order the plan
  meets them, each link pointing at the proof nodes that justify it.
Does not own: proving goals in order for any program (`prove_chain`) or summarising a proof
(`summarize`): both are crl/proof's.

How `plan_via` stays a single proof: the states get a segment number, `at(S, X, Y, M)`. The
rules of the world's program that mention `at` are rewritten to carry S; segment 0 starts
on S; for each subgoal i a rule `subgoal_i(X, Y, M) :- at(i-1, X, Y, M), <condition>` says
the subgoal holds, and `at(i, X, Y, M) :- subgoal_i(X, Y, M), chosen(i, X, Y, M)` starts the
next segment from the state the planner chose. `chosen` facts are the planner's picks, axioms
the checker need not trust: every one is used together with a proved `subgoal_i` lemma.
Segments are found one at a time (semi-naive iteration stops at the first `subgoal_i`), so
each is optimal given where the previous one ended; the total can exceed the unconstrained
optimum, and the output says by how much.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from crl.engine import evaluate
from crl.errors import UsageError, plural
from crl.program import Program
from crl.program.clauses import Clause, lower_rule
from crl.program.query import parse_query
from crl.syntax import nodes as n

from crl.planning.plan import Plan, check_replay, plan, read_plan, with_rules, world_of


@dataclass(frozen=True)
class ViaSegment:
    subgoal: str
    length: int
    end: tuple[int, int, int]       # (x, y, key mask) where the segment ends
    lemma: int                      # the proof node of its subgoal fact


@dataclass
class ViaPlan:
    plan: Plan
    segments: list[ViaSegment]
    optimum: int | None             # the unconstrained optimal length

    def describe(self, *, show_map: bool = True) -> str:
        from crl.planning.plan import describe

        if not self.plan.solvable:
            return describe(self.plan, show_map=show_map)
        lines = [describe(self.plan, show_map=show_map).rstrip("\n"), ""]
        start = 0
        for i, seg in enumerate(self.segments, start=1):
            steps = "no step: the agent is already there" if seg.length == 0 else \
                f"step {start + 1}" if seg.length == 1 else f"steps {start + 1}-{start + seg.length}"
            lines.append(f"segment {i}: {seg.subgoal}: {steps} ({plural(seg.length, 'move')}), lemma [{seg.lemma}]")
            start += seg.length
        extra = "" if self.optimum is None else (
            f", the unconstrained optimum is {self.optimum}" +
            (f" (+{self.plan.length - self.optimum} for the subgoals)" if self.plan.length > self.optimum else
             " (the subgoals cost nothing)"))
        count = len(self.segments) - 1
        lines.append(f"total: {plural(self.plan.length, 'move')} through {count} subgoal{'s' * (count != 1)}{extra}")
        return "\n".join(lines) + "\n"


def parse_subgoals(text: str) -> list[n.Atom]:
    """`has_key(a); at(3, 4)`: subgoals separated by ';' (or ','), each `has_key(K)` or `at(X, Y)`."""
    atoms = []
    for part in [p for p in text.replace(";", "\n").split("\n") if p.strip()]:
        query = parse_query(part, "--via")
        for lit in query.body:
            if not isinstance(lit, n.Atom) or (lit.pred, lit.arity) not in (("has_key", 1), ("at", 2)) or \
                    not all(isinstance(a, n.Const) for a in lit.args):
                raise UsageError(f"subgoal {lit} is not one of has_key(K) or at(X, Y) with constants",
                                 getattr(lit, "span", None), hint="e.g. --via 'has_key(a); at(3, 4); has_key(b)'")
            atoms.append(lit)
    if not atoms:
        raise UsageError("--via needs at least one subgoal", hint="e.g. --via 'has_key(a); has_key(b)'")
    return atoms


def condition(atom: n.Atom, program: Program) -> tuple[n.Literal, ...]:
    X, Y, M, B = n.Var("X"), n.Var("Y"), n.Var("M"), n.Var("B")
    if atom.pred == "has_key":
        letter = atom.args[0].value
        if (letter,) not in {(k,) for k, _ in program.facts.get("key_bit", ())}:
            raise UsageError(f"subgoal {atom}: the map has no key {n.format_value(letter)}")
        return (n.Atom("key_bit", (atom.args[0], B)), n.Comparison("!=", n.Binary("band", M, B), n.Const(0)))
    return (n.Comparison("=", X, atom.args[0]), n.Comparison("=", Y, atom.args[1]))


def _segmented(program: Program, subgoals: list[n.Atom]) -> Program:
    """The world's program with segment-numbered states and one lemma rule per subgoal."""
    S = "Seg"

    def carry(atom: n.Atom, segment: n.Term) -> n.Atom:
        return n.Atom(atom.pred, (segment,) + atom.args, atom.span) if atom.pred == "at" else atom

    rules: list[Clause] = []
    for clause in program.rules:
        mentions = clause.head.pred == "at" or any(isinstance(lit, n.Atom) and lit.pred == "at" for lit in clause.body)
        if not mentions:
            rules.append(dataclasses.replace(clause, id=len(rules)))
            continue
        seg: n.Term = n.Var(S)
        if not any(isinstance(lit, n.Atom) and lit.pred == "at" for lit in clause.body):
            seg = n.Const(0)  # the start rule: segment 0 begins on S
        head = carry(clause.head, seg)
        body = tuple(carry(lit, seg) if isinstance(lit, n.Atom) else lit for lit in clause.body)
        rules.append(Clause(len(rules), head, body, clause.span, str(Clause(0, head, body))))
    X, Y, M = n.Var("X"), n.Var("Y"), n.Var("M")
    for i, atom in enumerate(subgoals, start=1):
        name = f"subgoal_{i}"
        cond = condition(atom, program)
        lemma = n.Rule(n.Atom(name, (X, Y, M)), (n.Atom("at", (n.Const(i - 1), X, Y, M)),) + cond,
                       None, f"{name}(X, Y, M) :- at({i - 1}, X, Y, M), {', '.join(map(str, cond))}.  % {atom}")
        rules.append(lower_rule(lemma, len(rules)))
        seed = n.Rule(n.Atom("at", (n.Const(i), X, Y, M)),
                      (n.Atom(name, (X, Y, M)), n.Atom("chosen", (n.Const(i), X, Y, M))), None,
                      f"at({i}, X, Y, M) :- {name}(X, Y, M), chosen({i}, X, Y, M).")
        rules.append(lower_rule(seed, len(rules)))
    final = n.Rule(n.Atom("via_goal", (X, Y, M)), (n.Atom("at", (n.Const(len(subgoals)), X, Y, M)),
                                                   n.Atom("goal", (X, Y))), None,
                   f"via_goal(X, Y, M) :- at({len(subgoals)}, X, Y, M), goal(X, Y).")
    rules.append(lower_rule(final, len(rules)))
    arities = dict(program.arities)
    arities["at"] = (4, arities.get("at", (3, None))[1])
    arities["chosen"] = (4, None)
    arities["via_goal"] = (3, None)
    for i in range(1, len(subgoals) + 1):
        arities[f"subgoal_{i}"] = (3, None)
    facts = {pred: rows for pred, rows in program.facts.items() if pred != "at"}
    facts["chosen"] = set()
    return Program(rules, facts, [], arities, program.world, program.source)


def plan_via(program: Program, subgoals: list[n.Atom] | str) -> ViaPlan:
    """An optimal plan through `subgoals` in order, then to a goal, as one checkable proof."""
    if isinstance(subgoals, str):
        subgoals = parse_subgoals(subgoals)
    world = world_of(program)
    staged = _segmented(program, subgoals)
    chosen: set[tuple] = set()
    for i in range(1, len(subgoals) + 1):
        staged.facts["chosen"] = set(chosen)
        model = evaluate(staged, goals=[f"subgoal_{i}"], stop_when=f"subgoal_{i}", proofs=False)
        found = sorted(model.facts(f"subgoal_{i}"))
        if not found:
            where = "the start" if i == 1 else f"where segment {i - 1} ends"
            unsolved = Plan(with_rules(world, model), False,
                            explanation=f"subgoal {i} ({subgoals[i - 1]}) is not reachable from {where}")
            return ViaPlan(unsolved, [], None)
        chosen.add((i,) + found[0])
    staged.facts["chosen"] = chosen
    model = evaluate(staged, goals=["via_goal"], stop_when="via_goal")
    ends = sorted(model.facts("via_goal"))
    base = plan(program)
    if not ends:
        unsolved = Plan(with_rules(world, model), False,
                        explanation="no goal is reachable from where the last subgoal leaves the agent")
        return ViaPlan(unsolved, [], base.length if base.solvable else None)
    from crl.proof import extract

    proof = extract(model, "via_goal", ends[0])
    lemmas = frozenset(f"subgoal_{i}" for i in range(1, len(subgoals) + 1))
    result = read_plan(with_rules(world, model), proof, state_args=slice(1, 4), through=lemmas)
    from crl.grid import Simulator

    result.replay = Simulator(result.world).replay(result.moves)
    check_replay(result)
    segments = _segments(proof, subgoals)
    return ViaPlan(result, segments, base.length if base.solvable else None)


def _segments(proof, subgoals) -> list[ViaSegment]:
    """Where each segment ends, read off the proof: the subgoal lemmas and the final state."""
    nodes = proof.nodes
    states = [i for i, node in enumerate(nodes) if node.pred == "at"]
    by_segment: dict[int, list[int]] = {}
    for i in states:
        by_segment.setdefault(nodes[i].args[0], []).append(i)
    segments = []
    for k, atom in enumerate(subgoals, start=1):
        lemma = next(i for i, node in enumerate(nodes) if node.pred == f"subgoal_{k}")
        length = len(by_segment.get(k - 1, [])) - 1
        segments.append(ViaSegment(str(atom), length, nodes[lemma].args, lemma))
    last = len(subgoals)
    final = [i for i, node in enumerate(nodes) if node.pred == "via_goal"][-1]
    segments.append(ViaSegment("goal", len(by_segment.get(last, [])) - 1, nodes[final].args, final))
    return segments


# The chain behind a plan -------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Link:
    what: str           # "key a", "door A", "goal"
    step: int
    nodes: tuple[int, ...]  # proof nodes that justify it


def explain(result: Plan) -> list[Link]:
    """The keys the plan must hold before the doors it passes, in the order it meets them.

    A key belongs to the chain when the plan later passes a door it opens; a door when the
    plan passes it. Each link names the step and the proof nodes of that step's state and of
    the cell effect that needs or gives the key.
    """
    world = result.world
    doors_passed = [(s.number, world.doors[s.to]) for s in result.steps if s.to in world.doors]
    needed = {letter for _, letter in doors_passed}
    links: list[Link] = []
    seen_doors: set[tuple[int, int]] = set()
    for step in result.steps:
        node = result.proof.nodes[step.node]
        justification = (step.node,) + tuple(p for p in node.premises if result.proof.nodes[p].pred == "effect")
        if step.picked:
            for letter in step.picked:
                if letter in needed:
                    links.append(Link(f"key {letter}", step.number, justification))
        elif step.to in world.doors and step.to not in seen_doors:
            seen_doors.add(step.to)
            links.append(Link(f"door {world.doors[step.to].upper()}", step.number, justification))
    if result.steps:
        last = result.steps[-1]
        links.append(Link("goal", last.number, (last.node, len(result.proof.nodes) - 1)))
    return links


def explain_text(result: Plan) -> str:
    if not result.solvable:
        return result.explanation + "\n"
    links = explain(result)
    chain = " -> ".join(["start"] + [f"{link.what} (step {link.step})" for link in links])
    lines = [chain, ""]
    nodes = result.proof.nodes
    for link in links:
        lines.append(f"{link.what} at step {link.step}:")
        for i in link.nodes:
            node = nodes[i]
            rule = f"by {node.clause.text.strip()}  ({node.clause.where})" if node.clause else "axiom"
            lines.append(f"    [{i}] {node.fact}  {rule}")
    return "\n".join(lines) + "\n"
