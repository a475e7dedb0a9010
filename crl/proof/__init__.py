"""Proofs out of provenance: DAG extraction (extract.py) and encodings (encode.py)."""

from __future__ import annotations

from crl.errors import EvaluationError, UsageError
from crl.proof.encode import compare_program, program_digest, program_json, proof_json
from dataclasses import dataclass

from crl.proof.extract import Node, Proof, extract, extract_into, instantiate
from crl.syntax import nodes as n


def goal_atom(goal) -> n.Atom:
    """The single atom a prove request names (constants and variables allowed): text, or a
    `Query` (from `crl.parse_query`) of one atom."""
    from crl.engine import parse_query
    from crl.program import Query

    if not isinstance(goal, (str, Query)):
        raise UsageError(f"a goal is an atom as text, e.g. 'path(a, X)', or a Query; got {type(goal).__name__}")
    query = goal if isinstance(goal, Query) else parse_query(goal, "goal")
    if len(query.body) != 1 or not isinstance(query.body[0], n.Atom):
        raise UsageError(f"a goal is one atom, e.g. 'path(a, d)'; got {str(query)!r}",
                         hint="to prove each answer of a conjunction, name its head: add a rule and prove that")
    return query.body[0]


def matching_facts(model, atom: n.Atom) -> list[tuple]:
    """The facts of the model that match a goal atom: constants (and ground expressions) must be
    equal, a variable repeated must take one value, `_` matches anything.

    A goal whose predicate the program never mentions, or mentions with another arity, is an
    error (`unknown_predicate`, `arity_mismatch`), as it is in a query.
    """
    from crl.engine.model import check_atom
    from crl.program import arith

    check_atom(model.program, atom, "goal")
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
    rel = model.relation(atom.pred)
    if rel is None:
        return []
    if not any(isinstance(t, n.Var) for t in atom.args):
        row = tuple(pattern)
        return [row] if row in rel.facts else []
    out = []
    for row in rel.facts:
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


def prove(model, text, *, every: bool = False) -> list[Proof]:
    """Proofs of the facts matching the goal atom: the smallest one, or (every=True) all, smallest first.

    Raises UsageError with code `not_derivable` when nothing matches.
    """
    atom = goal_atom(text)
    rows = matching_facts(model, atom)
    if not rows:
        raise UsageError(f"{atom} is not derivable from the program", code="not_derivable")
    proofs = [extract(model, atom.pred, row) for row in rows]
    proofs.sort(key=len)
    return proofs if every else proofs[:1]


@dataclass(frozen=True)
class GoalSegment:
    """Gamma_{i-1} |- G_i: the nodes a goal added, and the earlier lemmas it reused."""

    goal: str
    fact: str
    first: int          # first node this goal added
    node: int           # the goal's own node
    lemmas: tuple[int, ...]  # nodes of earlier segments its steps use as premises


@dataclass
class ChainProof:
    proof: Proof
    segments: list[GoalSegment]

    def to_text(self) -> str:
        lines = []
        for i, seg in enumerate(self.segments, start=1):
            added = seg.node - seg.first + 1
            reuse = f", reusing lemma{'s' * (len(seg.lemmas) != 1)} {', '.join(f'[{x}]' for x in seg.lemmas)}" if seg.lemmas else ""
            lines.append(f"Gamma{i - 1} |- {seg.fact}: {added} new node{'s' * (added != 1)} "
                         f"[{seg.first}..{seg.node}]{reuse}")
        return "\n".join(lines) + "\n\n" + self.proof.to_text()


def prove_chain(model, goals: list[str]) -> ChainProof:
    """Prove goals in order, each with what the earlier ones established, as one DAG.

    Gamma0 |- G1 -> Gamma1 |- G2 -> ... : goal i's steps reuse, as lemmas, every fact an earlier
    goal's proof already holds, so each shared subproof appears once. For a goal with
    variables, the answer with the fewest new steps is taken.
    """
    index: dict[tuple, int] = {}
    nodes: list[Node] = []
    segments: list[GoalSegment] = []
    for text in goals:
        atom = goal_atom(text)
        rows = matching_facts(model, atom)
        if not rows:
            raise UsageError(f"{atom} is not derivable from the program", code="not_derivable")
        best = None
        for args in rows:
            trial_index, trial_nodes = dict(index), list(nodes)
            extract_into(model, atom.pred, args, trial_index, trial_nodes)
            if best is None or len(trial_nodes) < len(best[2]):
                best = (args, trial_index, trial_nodes)
        args, index, added = best
        first = len(nodes)
        nodes = added
        node = index[(atom.pred, args)]
        used = sorted({p for x in nodes[first:] for p in x.premises if p < first})
        if node < first:  # already proved by an earlier goal
            first = node
        segments.append(GoalSegment(text, n.format_fact(atom.pred, args), first, node, tuple(used)))
    # The last goal's node must be last for the Proof's `goal`; a goal proved earlier is re-pointed.
    proof = Proof(model, nodes) if segments[-1].node == len(nodes) - 1 else Proof(model, nodes[:segments[-1].node + 1])
    return ChainProof(proof, segments)


__all__ = ["ChainProof", "Node", "Proof", "GoalSegment", "extract_into", "prove_chain", "compare_program", "extract", "goal_atom", "instantiate", "matching_facts", "program_digest",
           "program_json", "proof_json", "prove"]
