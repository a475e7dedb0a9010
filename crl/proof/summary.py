"""Proof summaries: the longest chain of derived facts under a proof's goal.

Owns: `summarize(proof)` and `summarize_json(data)` (the same for a proof file), which
`crl explain` prints for a proof of any program. Heights are `Proof.heights`.
"""

from __future__ import annotations

from crl.errors import plural
from crl.proof.extract import Node, Proof


def summarize_json(data: dict) -> str:
    """`summarize` for a proof file (already checked). Its nodes carry the rule as the file gives it:
    `summarize` asks only whether a node has one."""
    nodes = [Node(node["fact"]["pred"], tuple(node["fact"]["args"]), node.get("rule"), tuple(node.get("premises", ())))
             for node in data["nodes"]]
    return summarize(Proof(None, nodes))


def summarize(proof) -> str:
    """The longest chain of derived facts under the goal, runs of one predicate folded.

    >>> import crl
    >>> m = crl.evaluate(crl.parse("e(1,2). e(2,3). e(3,4). p(X,Y) :- e(X,Y). p(X,Z) :- p(X,Y), e(Y,Z). g :- p(1,4)."))
    >>> print(summarize(m.proof("g")), end="")
    g  <-  p x3 (p(1,2) .. p(1,4))  <-  axioms e
    3 axioms, 4 steps, height 4
    """
    nodes = proof.nodes
    heights = proof.heights()
    chain: list[int] = []
    i = len(nodes) - 1
    while nodes[i].clause is not None:
        chain.append(i)
        derived = [p for p in nodes[i].premises if nodes[p].clause is not None]
        if not derived:
            break
        i = max(derived, key=lambda p: heights[p])
    leaves = sorted({nodes[p].pred for p in nodes[chain[-1]].premises if nodes[p].clause is None}) if chain else []
    runs: list[list[int]] = []
    for i in chain:
        if runs and nodes[runs[-1][-1]].pred == nodes[i].pred:
            runs[-1].append(i)
        else:
            runs.append([i])
    parts = []
    for run in runs:
        first, last = nodes[run[-1]], nodes[run[0]]
        if len(run) == 1:
            parts.append(first.fact)
        else:
            parts.append(f"{first.pred} x{len(run)} ({first.fact} .. {last.fact})")
    if leaves:
        parts.append("axioms " + ", ".join(leaves))
    return "  <-  ".join(parts) + f"\n{plural(proof.axioms, 'axiom')}, {plural(proof.steps, 'step')}, height {heights[-1]}\n"
