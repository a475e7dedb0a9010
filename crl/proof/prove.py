"""Goals -> proofs: the proof of one goal, and of goals in order as one DAG.

Owns: `prove` (the smallest proof of what a goal atom matches, or every one) and
`prove_chain` (Gamma0 |- G1 -> Gamma1 |- G2 -> ...: each goal's steps reuse, as lemmas, what
the earlier goals' proofs hold), with `GoalSegment` and `ChainProof`. Does not own what a goal
is or what it matches (crl/program/query.py, `Model.matching`) or the walk over provenance
(extract.py).
"""

from __future__ import annotations

from dataclasses import dataclass

from crl.errors import UsageError
from crl.program.query import goal_atom
from crl.proof.extract import Lemmas, Node, Proof, extract, extract_into
from crl.syntax import nodes as n


def prove(model, text, *, every: bool = False, lemmas: Lemmas | None = None) -> list[Proof]:
    """Proofs of the facts matching the goal atom: the smallest one, or (every=True) all, smallest first.

    Raises UsageError with code `not_derivable` when nothing matches.
    """
    atom = goal_atom(text)
    rows = model.matching(atom)
    if not rows:
        raise UsageError(f"{atom} is not derivable from the program", code="not_derivable")
    lemmas = {} if lemmas is None else lemmas
    proofs = [extract(model, atom.pred, row, lemmas) for row in rows]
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


def prove_chain(model, goals: list[str], lemmas: Lemmas | None = None) -> ChainProof:
    """Prove goals in order, each with what the earlier ones established, as one DAG.

    Gamma0 |- G1 -> Gamma1 |- G2 -> ... : goal i's steps reuse, as lemmas, every fact an earlier
    goal's proof already holds, so each shared subproof appears once. For a goal with
    variables, the answer with the fewest new steps is taken.
    """
    lemmas = {} if lemmas is None else lemmas
    index: dict[tuple, int] = {}
    nodes: list[Node] = []
    segments: list[GoalSegment] = []
    for text in goals:
        atom = goal_atom(text)
        rows = model.matching(atom)
        if not rows:
            raise UsageError(f"{atom} is not derivable from the program", code="not_derivable")
        best = None
        for args in rows:
            trial_index, trial_nodes = dict(index), list(nodes)
            extract_into(model, atom.pred, args, trial_index, trial_nodes, lemmas)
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
