"""The kernel: the match-or-fail rules that decide whether a well-formed proof is valid.

Owns the meaning of a proof. `schema.read` has already checked its shape, so every field has its type and every
node's id is its index. The proof claims that its goal holds in the perfect model of the embedded program over the
embedded axioms; the kernel accepts it when

  * the program's sha256 is the recorded one,
  * every axiom node's fact is among "axioms" (and in its predicate's extension, when the proof gives one),
  * every rule node is an instance of its rule under its subst: the head is the node's fact, each positive atom is
    the fact of an earlier node, each comparison gives the recorded values and holds, and each negated atom has
    no match in the closed world of `evaluate.Models`,
  * the goal is the fact of some node.

Each rule below either matches or raises `Reject` naming the mismatch; nothing is searched for. Invariant: apart
from `Models` (run once per negated derived predicate, and memoised), the work is linear in the size of the proof.
"""

from __future__ import annotations

from dataclasses import dataclass

from crl.checker.evaluate import Join, Models
from crl.checker.schema import Atom, AxiomNode, Cmp, Fact, Proof, Rule, RuleNode, Var, program_digest
from crl.checker.terms import (Reject, holds, render_atom, render_const, render_fact, render_literal, render_rule,
                               render_term, value, variables)


@dataclass(frozen=True)
class Result:
    """A verdict. For an invalid proof the counts still describe the proof as given, and `digest` is always the
    sha256 of its embedded program as the checker computed it."""

    valid: bool
    message: str
    steps: int
    axioms: int
    constructive: bool
    digest: str


@dataclass(frozen=True)
class _Shape:
    """A rule's body split by kind, and the variables a subst for it must bind."""

    positives: tuple
    negatives: tuple
    comparisons: tuple
    variables: frozenset  # of the head, the positive atoms and the comparisons
    existential: frozenset  # occurring only in negated atoms
    absent: tuple  # a Join per negated atom, for a subst that binds `variables`


def _shape(rule: Rule) -> _Shape:
    positives = tuple(lit for lit in rule.body if isinstance(lit, Atom) and not lit.negated)
    negatives = tuple(lit for lit in rule.body if isinstance(lit, Atom) and lit.negated)
    comparisons = tuple(lit for lit in rule.body if isinstance(lit, Cmp))
    bound = set().union(*(variables(part) for part in (rule.head, *positives, *comparisons)))
    negated = set().union(*(variables(atom) for atom in negatives))
    return _Shape(positives, negatives, comparisons, frozenset(bound), frozenset(negated - bound),
                  tuple(Join(atom.args, bound) for atom in negatives))


def check_proof(proof: Proof) -> Result:
    """The verdict on a proof `schema.read` returned."""
    digest = program_digest(proof.program)
    shapes = [_shape(rule) for rule in proof.rules]
    derived = {rule.head.pred for rule in proof.rules}
    negates_derived = [any(atom.pred in derived for atom in shape.negatives) for shape in shapes]
    steps = [node for node in proof.nodes if isinstance(node, RuleNode)]
    constructive = not any(node.rule < len(shapes) and negates_derived[node.rule] for node in steps)

    def result(valid: bool, message: str) -> Result:
        return Result(valid, message, len(steps), len(proof.nodes) - len(steps), constructive, digest)

    models = Models(proof.rules, proof.extensions)
    facts = []
    try:
        if proof.program_sha256 != digest:
            raise Reject(f"the embedded program does not match its digest: program_sha256 is "
                         f"{_short(proof.program_sha256)} but the program hashes to {_short(digest)}")
        for node in proof.nodes:
            try:
                if isinstance(node, AxiomNode):
                    _axiom(node, proof)
                else:
                    _step(node, proof.rules, shapes, facts, models, derived)
            except Reject as err:
                kind = "axiom" if isinstance(node, AxiomNode) else "step"
                # The rule is shown as its structure says, the structure being what was checked.
                by = f"; by rule {node.rule}: {render_rule(proof.rules[node.rule])}" \
                    if kind == "step" and node.rule < len(proof.rules) else ""
                raise Reject(f"{kind} {node.id} {render_fact(node.fact)}: {err}{by}") from None
            facts.append(node.fact)
        if proof.goal not in set(facts):
            raise Reject(f"the goal {render_fact(proof.goal)} is not the fact of any node")
    except Reject as err:
        return result(False, f"invalid: {err}")
    return result(True, f"valid: {render_fact(proof.goal)}: {_count(len(steps), 'step')}, "
                        f"{_count(len(proof.nodes) - len(steps), 'axiom')}, "
                        f"{'constructive' if constructive else 'non-constructive'}, program sha256 {_short(digest)}")


def _axiom(node: AxiomNode, proof: Proof) -> None:
    # An axiom must also be in its predicate's extension, or a negated literal could be checked against an
    # extension that leaves out a fact the proof itself uses.
    if node.fact not in proof.axioms:
        raise Reject("the fact is not among the proof's axioms")
    extension = proof.extensions.get(node.fact.pred)
    if extension is not None and node.fact.args not in extension:
        raise Reject(f"the fact is missing from the extension of {node.fact.pred}")


def _step(node: RuleNode, rules: tuple, shapes: list, facts: list, models: Models, derived: set) -> None:
    if node.rule >= len(rules):
        raise Reject(f"rule {node.rule} does not exist (the program has {_count(len(rules), 'rule')})")
    rule, shape, subst = rules[node.rule], shapes[node.rule], node.subst
    _subst(subst, shape, rule.id)

    try:
        head = tuple([value(arg, subst) for arg in rule.head.args])
    except Reject as err:
        raise Reject(f"the head: {err}") from None
    if rule.head.pred != node.fact.pred or head != node.fact.args:
        raise Reject(f"the head of rule {rule.id} under the subst is {render_fact(Fact(rule.head.pred, head))}")

    if len(node.premises) != len(shape.positives):
        raise Reject(f"{_count(len(node.premises), 'premise')} given, but rule {rule.id} has "
                     f"{_count(len(shape.positives), 'positive body atom')}")
    for i, (premise, atom) in enumerate(zip(node.premises, shape.positives), 1):
        if premise >= node.id:
            raise Reject(f"premise {i} is node {premise}, which does not come before this step")
        needed = tuple([subst[arg.name] if type(arg) is Var else arg for arg in atom.args])  # constants, variables
        if facts[premise].pred != atom.pred or facts[premise].args != needed:
            raise Reject(f"premise {i} is {render_fact(facts[premise])} but the rule instance needs "
                         f"{render_fact(Fact(atom.pred, needed))}")

    if len(node.checks) != len(shape.comparisons):
        raise Reject(f"{_count(len(node.checks), 'check')} recorded, but rule {rule.id} has "
                     f"{_count(len(shape.comparisons), 'comparison')}")
    for i, (check, cmp) in enumerate(zip(node.checks, shape.comparisons), 1):
        if check.op != cmp.op:
            raise Reject(f"check {i} records the op {check.op}, but the rule's comparison is {render_literal(cmp)}")
        for side, term, recorded in (("left", cmp.left, check.left), ("right", cmp.right, check.right)):
            try:
                computed = value(term, subst)
            except Reject as err:
                raise Reject(f"check {i}: {err}") from None
            if computed != recorded:
                raise Reject(f"check {i}: the {side} side {render_term(term)} is {render_const(computed)} under "
                             f"the subst, but the proof records {render_const(recorded)}")
        try:
            if not holds(cmp.op, check.left, check.right):
                raise Reject(f"{render_literal(cmp)} does not hold: {render_const(check.left)} {cmp.op} "
                             f"{render_const(check.right)}")
        except Reject as err:
            raise Reject(f"check {i}: {err}") from None

    for atom, join in zip(shape.negatives, shape.absent):
        try:
            relation = models.relation(atom.pred)
        except Reject as err:
            raise Reject(f"not {_instance(atom, subst)}: {err}") from None
        witness = join.first(relation, subst)
        if witness is not None:
            where = (f"the model of {atom.pred} recomputed from its cone" if atom.pred in derived
                     else f"the extension of {atom.pred}")
            raise Reject(f"not {_instance(atom, subst)} fails: {render_fact(Fact(atom.pred, witness))} is in {where}")


def _subst(subst: dict, shape: _Shape, rule_id: int) -> None:
    """The subst binds exactly the rule's variables outside negated atoms."""
    missing = shape.variables - subst.keys()
    if missing:
        raise Reject(f"the subst does not bind {min(missing)}, a variable of rule {rule_id}")
    extra = subst.keys() - shape.variables
    if extra:
        name = min(extra)
        if name in shape.existential:
            raise Reject(f"the subst binds {name}, which is existential in rule {rule_id} (it occurs only in "
                         f"negated atoms)")
        raise Reject(f"the subst binds {name}, which is not a variable of rule {rule_id}")


def _instance(atom: Atom, subst: dict) -> str:
    """A negated atom under the subst; its existential variables keep their names."""
    return render_atom(atom.pred, [render_const(subst[arg.name]) if isinstance(arg, Var) and arg.name in subst
                                   else render_term(arg) for arg in atom.args])


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _short(digest: str) -> str:
    return digest[:12] + "…"
