"""Provenance -> proof DAGs: the derivation of one fact, each shared subproof once.

Owns: `Proof` (nodes in topological order, premises by earlier index) and `extract`, which
walks the recorded provenance iteratively, so its cost is linear in the proof's size and no
Python recursion depends on the proof's depth. Also rebuilds each step's substitution and
builtin checks from the rule and its premises, which is why the engine stores neither.

Owns two caches of that work, neither stored on the model or the clauses it describes:
- `Lemmas`, the steps built so far, by fact. Its owner is whoever extracts several proofs and
  passes it in (`crl.api.Model` for its proofs, the replanner across edits); without one,
  each extraction builds its own. A step is reused only while its fact's recorded provenance
  is the one it was built from (same rule id, same premises), so a `Lemmas` stays valid
  while the model changes, as long as the rule ids name the same rules.
- each clause's `_Shape` (what `instantiate` needs), kept while the clause lives, by identity:
  a shape depends on the clause alone and the clause is frozen.
"""

from __future__ import annotations

import weakref

from crl.errors import UsageError
from crl.program import arith
from crl.program.clauses import Clause
from crl.syntax import nodes as n


class Node:
    """One node of a proof: a fact and, unless it is an axiom, the rule instance that derives it.

    A plain class with slots rather than a dataclass: proofs have hundreds of thousands of
    nodes, and this is built once per node. Treat it as immutable.
    """

    __slots__ = ("pred", "args", "clause", "premises", "subst", "checks")

    def __init__(self, pred: str, args: tuple, clause: Clause | None, premises: tuple[int, ...] = (),
                 subst: tuple[tuple[str, object], ...] = (), checks: tuple[tuple[str, object, object], ...] = ()):
        self.pred = pred
        self.args = args
        self.clause = clause          # None: an axiom (input fact)
        self.premises = premises      # node ids, one per positive body atom, in body order
        self.subst = subst
        self.checks = checks          # (op, left value, right value) per comparison, in body order

    @property
    def fact(self) -> str:
        return n.format_fact(self.pred, self.args)

    def __repr__(self) -> str:
        return f"Node({self.fact}, {'axiom' if self.clause is None else f'rule {self.clause.id}'})"


class Proof:
    """A derivation DAG of `goal`; `nodes[-1]` is the goal, premises always precede their node."""

    def __init__(self, model, nodes: list[Node]):
        self.model = model
        self.nodes = nodes

    @property
    def goal(self) -> Node:
        return self.nodes[-1]

    @property
    def steps(self) -> int:
        return sum(1 for node in self.nodes if node.clause is not None)

    @property
    def axioms(self) -> int:
        return sum(1 for node in self.nodes if node.clause is None)

    def heights(self) -> list[int]:
        out: list[int] = []
        for node in self.nodes:
            out.append(1 + max((out[p] for p in node.premises), default=0) if node.clause is not None else 0)
        return out

    @property
    def height(self) -> int:
        return self.heights()[-1]

    def __len__(self) -> int:
        return len(self.nodes)

    def to_json(self) -> dict:
        from crl.proof.encode import proof_json

        return proof_json(self)

    def to_text(self) -> str:
        from crl.proof.encode import proof_text

        return proof_text(self)

    def to_dot(self) -> str:
        from crl.proof.encode import proof_dot

        return proof_dot(self)


Lemmas = dict
"""The steps extraction built, `(pred, args) -> (provenance, clause, premise keys, subst, checks)`."""


def extract(model, pred: str, args: tuple, lemmas: Lemmas | None = None) -> Proof:
    """The recorded derivation of `pred(args)` as a DAG, in topological order."""
    nodes: list[Node] = []
    extract_into(model, pred, args, {}, nodes, lemmas)
    return Proof(model, nodes)


def extract_into(model, pred: str, args: tuple, index: dict[tuple, int], nodes: list[Node],
                 lemmas: Lemmas | None = None) -> int:
    """Append the derivation of `pred(args)` to `nodes`, reusing every fact already in `index`.

    Returns the node id of the fact. Each step built is kept in `lemmas` (the caller's, or
    one for this call), so a later extraction given the same `lemmas` builds no step twice.
    """
    if not model.proofs:
        raise UsageError("this model was evaluated without proofs", hint="evaluate with proofs=True (the default)")
    if not model.contains(pred, args):
        raise UsageError(f"{n.format_fact(pred, args)} is not in the model")
    rules = {clause.id: clause for clause in model.program.rules}
    if lemmas is None:
        lemmas = {}
    stack: list[tuple[str, tuple, bool]] = [(pred, tuple(args), False)]
    while stack:
        p, a, expanded = stack.pop()
        key = (p, a)
        if key in index:
            continue
        prov = model.provenance(p, a)
        step = lemmas.get(key)
        # A lemma is keyed by its fact and valid while the fact has the same derivation: the
        # same rule and the same premises (which are checked in turn when visited).
        if step is None or step[0] != prov:
            if prov is None:
                step = (None, None, (), (), ())
            else:
                clause = rules[prov[0]]
                premise_keys = tuple(zip(_shape(clause).preds, prov[1:]))
                subst, checks = instantiate(clause, [fact for _, fact in premise_keys])
                step = (prov, clause, premise_keys, tuple(subst.items()), checks)
            lemmas[key] = step
        _, clause, premise_keys, subst, checks = step
        if clause is not None and not expanded:
            stack.append((p, a, True))
            for premise in reversed(premise_keys):
                if premise not in index:
                    stack.append((premise[0], premise[1], False))
            continue
        index[key] = len(nodes)
        nodes.append(Node(p, a, clause, tuple([index[k] for k in premise_keys]), subst, checks))
    return index[(pred, tuple(args))]


def instantiate(clause: Clause, premises: list[tuple]) -> tuple[dict, tuple]:
    """Rebuild a step's substitution from its premises, and the values of its comparisons."""
    shape = _shape(clause)
    subst: dict[str, object] = {}
    for names, fact in zip(shape.atom_vars, premises):
        for position, name in names:
            subst[name] = fact[position]
    for target, source in shape.bindings:
        if target not in subst:
            subst[target] = source(subst)
    ordered = {name: subst[name] for name in shape.variables if name in subst}
    checks = tuple((op, left(ordered), right(ordered)) for op, left, right in shape.comparisons)
    return ordered, checks


_SHAPES: dict[int, _Shape] = {}  # id(clause) -> its shape, while the clause lives


def _shape(clause: Clause) -> _Shape:
    # By identity: hashing a clause hashes its whole syntax tree, which costs more than a step.
    shape = _SHAPES.get(id(clause))
    if shape is None:
        shape = _SHAPES[id(clause)] = _Shape(clause)
        # Runs as the clause is freed, before its id can be reused; nothing to do at exit.
        weakref.finalize(clause, _SHAPES.pop, id(clause), None).atexit = False
    return shape


def _term(term: n.Term):
    """A term as a function of a substitution: one closure per node, built once per clause."""
    if isinstance(term, n.Const):
        value = term.value
        return lambda subst: value
    if isinstance(term, n.Var):
        name = term.name
        return lambda subst: subst[name]
    if isinstance(term, n.Negate):
        inner = _term(term.operand)
        return lambda subst: arith.negate(inner(subst))
    op, left, right = arith.BINARY[term.op], _term(term.left), _term(term.right)
    return lambda subst: op(left(subst), right(subst))


class _Shape:
    """What `instantiate` needs of a clause, worked out once per clause."""

    def __init__(self, clause: Clause):
        self.preds = [atom.pred for atom in clause.positives]
        self.atom_vars = [tuple((i, t.name) for i, t in enumerate(atom.args) if isinstance(t, n.Var))
                          for atom in clause.positives]
        comparisons = [lit for lit in clause.body if isinstance(lit, n.Comparison)]
        self.comparisons = [(c.op, _term(c.left), _term(c.right)) for c in comparisons]
        self.variables = clause.variables()
        # The equations that bind a variable, in an order where each one's source is bound.
        bound = {name for names in self.atom_vars for _, name in names}
        self.bindings: list[tuple[str, n.Term]] = []
        pending = [c for c in comparisons if c.op == "="]
        changed = True
        while changed:
            changed = False
            for lit in list(pending):
                for target, source in ((lit.left, lit.right), (lit.right, lit.left)):
                    if isinstance(target, n.Var) and target.name not in bound and \
                            all(v in bound for v in n.variables(source)):
                        self.bindings.append((target.name, _term(source)))
                        bound.add(target.name)
                        pending.remove(lit)
                        changed = True
                        break

