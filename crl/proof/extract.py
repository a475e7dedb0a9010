"""Provenance -> proof DAGs: the derivation of one fact, each shared subproof once.

Owns: `Proof` (nodes in topological order, premises by earlier index) and `extract`, which
walks the recorded provenance iteratively, so its cost is linear in the proof's size and no
Python recursion depends on the proof's depth; without lemmas, from a plain model, it walks
the provenance as rows (`_rows`), from which the nodes are made only when first read. Also
rebuilds each step's substitution and builtin checks from the rule and its premises, which is
why the engine stores neither.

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

from crl import collector
from crl.engine.model import Model
from crl.engine.relation import Derived
from crl.errors import UsageError
from crl.program import arith
from crl.program.clauses import Clause
from crl.syntax import nodes as n


class Node:
    """One node of a proof: a fact and, unless it is an axiom, the rule instance that derives it.

    A plain class with slots rather than a dataclass: proofs have hundreds of thousands of
    nodes, and this is built once per node. Treat it as immutable. `subst` and `checks` are
    given, or rebuilt when first read (`rebuild`: the rule's compiled `instantiate` and the
    fact's provenance, its rule id and its premises' arguments): a plan's proof is counted and
    followed, and its substitutions are only read when it is written out.
    """

    __slots__ = ("pred", "args", "clause", "premises", "_subst", "_checks", "_rebuild")

    def __init__(self, pred: str, args: tuple, clause: Clause | None, premises: tuple[int, ...] = (),
                 subst: tuple[tuple[str, object], ...] = (), checks: tuple[tuple[str, object, object], ...] = (),
                 rebuild: tuple | None = None):
        self.pred = pred
        self.args = args
        self.clause = clause          # None: an axiom (input fact)
        self.premises = premises      # node ids, one per positive body atom, in body order
        self._subst = subst
        self._checks = checks         # (op, left value, right value) per comparison, in body order
        self._rebuild = rebuild

    @property
    def subst(self) -> tuple[tuple[str, object], ...]:
        if self._rebuild is not None:
            self._rebuilt()
        return self._subst

    @property
    def checks(self) -> tuple[tuple[str, object, object], ...]:
        if self._rebuild is not None:
            self._rebuilt()
        return self._checks

    def _rebuilt(self) -> None:
        instantiate, prov = self._rebuild  # the rule's `instantiate`, and the provenance: (rule id, premises...)
        self._subst, self._checks = instantiate(prov[1:])
        self._rebuild = None

    @property
    def fact(self) -> str:
        return n.format_fact(self.pred, self.args)

    def __repr__(self) -> str:
        return f"Node({self.fact}, {'axiom' if self.clause is None else f'rule {self.clause.id}'})"


class Proof:
    """A derivation DAG of `goal`; `nodes[-1]` is the goal, premises always precede their node.

    Made either from its `nodes` or, by `extract`, from `rows`, one `(pred, args, clause, premises,
    rebuild)` per node (`rebuild`: what rebuilds its subst and checks, None for an axiom): the nodes
    are then made from the rows when first read. `crl plan` counts a plan's proof and follows its
    chain of states (`rows`), and reads its nodes only when it writes the proof out.
    """

    def __init__(self, model, nodes: list[Node] | None = None, *, rows: list[tuple] | None = None):
        self.model = model
        self._nodes = nodes
        self._rows = rows
        self._goal: Node | None = None  # the goal's node, made before the others if read first

    @staticmethod
    def _node(pred, args, clause, premises, rebuild) -> Node:
        return Node(pred, args, None) if clause is None else Node(pred, args, clause, premises, (), (), rebuild)

    @property
    def nodes(self) -> list[Node]:
        if self._nodes is None:
            make = self._node
            nodes = [make(*row) for row in self._rows[:-1]]
            nodes.append(self.goal)
            self._nodes = nodes
        return self._nodes

    @property
    def rows(self) -> list[tuple]:
        """`(pred, args, clause, premises, ...)` per node, in the nodes' order: what reading a proof's
        shape needs, without its nodes (fields past the fourth are extraction's own)."""
        if self._rows is None:
            self._rows = [(node.pred, node.args, node.clause, node.premises) for node in self._nodes]
        return self._rows

    @property
    def goal(self) -> Node:
        if self._nodes is not None:
            return self._nodes[-1]
        if self._goal is None:
            self._goal = self._node(*self._rows[-1])
        return self._goal

    @property
    def steps(self) -> int:
        if self._nodes is None:
            return sum(1 for row in self._rows if row[2] is not None)
        return sum(1 for node in self._nodes if node.clause is not None)

    @property
    def axioms(self) -> int:
        return len(self) - self.steps

    def heights(self) -> list[int]:
        out: list[int] = []
        for row in self.rows:
            out.append(1 + max((out[p] for p in row[3]), default=0) if row[2] is not None else 0)
        return out

    @property
    def height(self) -> int:
        return self.heights()[-1]

    def instances(self):
        """`(pred, args, clause, premises, subst, checks)` per node, in order: what writing a proof out reads.
        From rows, each step's subst and checks are rebuilt as it is read, and no node is made."""
        if self._nodes is not None:
            for node in self._nodes:
                yield node.pred, node.args, node.clause, node.premises, node.subst, node.checks
            return
        for pred, args, clause, premises, rebuild in self._rows:
            if clause is None:
                yield pred, args, None, (), (), ()
            else:
                subst, checks = rebuild[0](rebuild[1][1:])
                yield pred, args, clause, premises, subst, checks

    def clauses(self):
        """The clause of each node (None for an axiom), in order."""
        if self._nodes is not None:
            return [node.clause for node in self._nodes]
        return [row[2] for row in self._rows]

    def __len__(self) -> int:
        return len(self._nodes if self._nodes is not None else self._rows)

    def to_json(self, program: bool = True) -> dict:
        """The proof as a `crl-proof` document; `program=False` without its program and digest."""
        from crl.proof.encode import proof_json

        return proof_json(self, program)

    def to_text(self) -> str:
        from crl.proof.encode import proof_text

        return proof_text(self)

    def to_dot(self) -> str:
        from crl.proof.encode import proof_dot

        return proof_dot(self)


Lemmas = dict
"""The steps extraction built, `(pred, args) -> (provenance, clause, premise keys, subst, checks)`."""


def extract(model, pred: str, args: tuple, lemmas: Lemmas | None = None) -> Proof:
    """The recorded derivation of `pred(args)` as a DAG, in topological order.

    Without `lemmas`, from a model whose provenance is read straight off its relations, the
    walk is `_rows`: the nodes `extract_into` appends, in its order, as rows (`Proof`)."""
    if lemmas is None and type(model).provenance is Model.provenance:
        _check_goal(model, pred, args)
        with collector.paused():
            return Proof(model, rows=_rows(model, pred, tuple(args)))
    nodes: list[Node] = []
    extract_into(model, pred, args, {}, nodes, lemmas)
    return Proof(model, nodes)


def _check_goal(model, pred: str, args) -> None:
    if not model.proofs:
        raise UsageError("this model was evaluated without proofs", hint="evaluate with proofs=True (the default)")
    if not model.contains(pred, tuple(args)):
        raise UsageError(f"{n.format_fact(pred, tuple(args))} is not in the model")


def _rows(model, pred: str, args: tuple) -> list[tuple]:
    """The derivation of `pred(args)` (in the model) as `Proof` rows: a depth-first walk, premises in
    body order, each fact a row once, after its premises.

    The same walk as `extract_into`'s, with what a proof of thousands of steps costs per fact cut
    down: the fact being built is in locals and its unfinished ancestors on a stack, each with
    the premise it waits for, so a premise is looked up once (its node id, or its provenance if
    it has none yet) and every fact's arguments are hashed three times in all.
    """
    relation, provenance = model.relation, model.provenance
    index: dict[str, dict[tuple, int]] = {}    # predicate -> its facts' node ids
    rules: dict[int, tuple] = {}    # rule id -> (clause, body predicates, their index and facts, instantiate)
    rows: list[tuple] = []
    append = rows.append

    def rule_of(rule: int) -> tuple:
        clause, preds, instantiate = _rule({}, model, rule)
        for body in preds:
            if body not in index:
                index[body] = {}
        rules[rule] = found = (clause, preds, tuple(index[body] for body in preds),
                               tuple(relation(body).facts for body in preds), instantiate)
        return found

    prov = relation(pred).facts[args]
    if type(prov) is Derived:
        prov = provenance(pred, args)
    if prov is None:
        return [(pred, args, None, (), None)]
    index.setdefault(pred, {})
    # The fact being built: pred(args), derived as prov records by rule; premise k of prov (its
    # body atom k - 1) is the next to look up, and ids holds the node ids of those before it.
    rule = rules.get(prov[0]) or rule_of(prov[0])
    k, end, ids = 1, len(prov), []
    stack: list[tuple] = []
    push, pop = stack.append, stack.pop
    while True:
        while k < end:
            premise = prov[k]
            known = rule[2][k - 1]
            i = known.get(premise)
            if i is None:
                body = rule[1][k - 1]
                sub = rule[3][k - 1][premise]
                if sub is not None:  # a derived premise not built yet: build it first, then come back
                    push((pred, args, prov, rule, k, ids))
                    pred, args, prov = body, premise, provenance(body, premise) if type(sub) is Derived else sub
                    rule = rules.get(prov[0]) or rule_of(prov[0])
                    k, end, ids = 1, len(prov), []
                    continue
                i = known[premise] = len(rows)
                append((body, premise, None, (), None))
            ids.append(i)
            k += 1
        i = index[pred][args] = len(rows)
        # No subst yet: in its place what rebuilds it and the checks, should the node's be read (`Node`).
        append((pred, args, rule[0], tuple(ids), (rule[4], prov)))
        if not stack:
            return rows
        pred, args, prov, rule, k, ids = pop()
        end = len(prov)
        ids.append(i)
        k += 1


def extract_into(model, pred: str, args: tuple, index: dict[tuple, int], nodes: list[Node],
                 lemmas: Lemmas | None = None) -> int:
    """Append the derivation of `pred(args)` to `nodes`, reusing every fact already in `index`.

    Returns the node id of the fact. Given `lemmas`, each step built is kept there, so a later
    extraction given the same `lemmas` builds no step twice; without, nothing is kept beyond
    `index` and `nodes`. Runs with the cyclic collector paused (crl/collector.py): steps and
    nodes form no cycle, and a collection would walk the whole model again for every few
    hundred nodes built.
    """
    if not model.proofs:
        raise UsageError("this model was evaluated without proofs", hint="evaluate with proofs=True (the default)")
    args = tuple(args)
    if not model.contains(pred, args):
        raise UsageError(f"{n.format_fact(pred, args)} is not in the model")
    goal = (pred, args)
    if goal in index:
        return index[goal]
    provenance = model.provenance
    # A model type that reads provenance its own way (DuckDB's rows, a bounded model's limits) is
    # asked for every fact; the plain one's is read straight off its relations.
    direct = type(model).provenance is Model.provenance
    facts_of: dict[str, object] = {}   # predicate -> its tuples and their provenance, for this call
    rules: dict[int, tuple] = {}       # rule id -> (clause, body predicates, instantiate), for this call
    # Each entry is a fact and its step once built: a fact is visited once to build its step
    # and push its missing premises, and once more, after them, to become a node. Facts are
    # (pred, args) keys; an axiom becomes a node at its first visit.
    stack: list[tuple[tuple, tuple | None]] = [(goal, None)]
    push, pop, append, position = stack.append, stack.pop, nodes.append, index.__getitem__
    with collector.paused():
        while stack:
            key, step = pop()
            if step is None:
                if key in index:
                    continue
                if direct:
                    facts = facts_of.get(key[0])
                    if facts is None:
                        facts = facts_of[key[0]] = model.relation(key[0]).facts
                    prov = facts[key[1]]
                    if type(prov) is Derived:
                        prov = provenance(*key)
                else:
                    prov = provenance(*key)
                if lemmas is not None:
                    step = lemmas.get(key)
                    # A lemma is keyed by its fact and valid while the fact has the same derivation: the
                    # same rule and the same premises (which are checked in turn when visited).
                    if step is None or step[0] != prov:
                        step = lemmas[key] = _AXIOM if prov is None else _step_of(rules, model, prov)
                elif prov is not None:
                    # No lemma to keep: a step with no subst yet, and in place of its checks what
                    # rebuilds both, should the node's be read (`Node`).
                    clause, preds, instantiate = rules.get(prov[0]) or _rule(rules, model, prov[0])
                    step = prov, clause, tuple(zip(preds, prov[1:])), None, (instantiate, prov)
                if prov is None:
                    index[key] = len(nodes)
                    append(Node(key[0], key[1], None))
                    continue
                waiting = False
                for premise in reversed(step[2]):
                    if premise not in index:
                        if not waiting:
                            push((key, step))
                            waiting = True
                        push((premise, None))
                if waiting:
                    continue
            _, clause, premise_keys, subst, checks = step
            index[key] = len(nodes)
            premise_ids = tuple(map(position, premise_keys))
            if subst is None:
                append(Node(key[0], key[1], clause, premise_ids, (), (), checks))
            else:
                append(Node(key[0], key[1], clause, premise_ids, subst, checks))
    return index[goal]


_AXIOM = (None, None, (), (), ())


def _step_of(rules: dict[int, tuple], model, prov: tuple) -> tuple:
    """A lemma: `(provenance, clause, premise keys, subst, checks)` of a fact derived as `prov` records."""
    clause, preds, instantiate = rules.get(prov[0]) or _rule(rules, model, prov[0])
    premises = prov[1:]
    subst, checks = instantiate(premises)
    return prov, clause, tuple(zip(preds, premises)), subst, checks


def _rule(rules: dict[int, tuple], model, rule: int) -> tuple:
    """`rules[rule]`: the clause with that id, its body's predicates and its `instantiate`."""
    clause = next(clause for clause in model.program.rules if clause.id == rule)
    shape = _shape(clause)
    rules[rule] = clause, shape.preds, shape.instantiate
    return rules[rule]


def instantiate(clause: Clause, premises: list[tuple]) -> tuple[dict, tuple]:
    """Rebuild a step's substitution from its premises, and the values of its comparisons."""
    subst, checks = _shape(clause).instantiate(tuple(premises))
    return dict(subst), checks


_INLINE = {"+": "+", "-": "-", "*": "*", "band": "&", "bor": "|", "bxor": "^"}  # the same as arith's, on integers
_SHAPES: dict[int, _Shape] = {}  # id(clause) -> its shape, while the clause lives


def _shape(clause: Clause) -> _Shape:
    # By identity: hashing a clause hashes its whole syntax tree, which costs more than a step.
    shape = _SHAPES.get(id(clause))
    if shape is None:
        shape = _SHAPES[id(clause)] = _Shape(clause)
        # Runs as the clause is freed, before its id can be reused; nothing to do at exit.
        weakref.finalize(clause, _SHAPES.pop, id(clause), None).atexit = False
    return shape


class _Shape:
    """What rebuilding a step needs of a clause, worked out once per clause.

    `instantiate(premises) -> (subst, checks)` is compiled to Python from the clause: read each
    variable off the premise it first occurs in, compute those bound by an equation only, then
    the two sides of every comparison, in body order, with the operators of crl/program/arith.py.
    Generated names only (`v0`, `c0`, `op0`); every value of the clause reaches the code through
    its namespace, none through its text.
    """

    def __init__(self, clause: Clause):
        self.preds = [atom.pred for atom in clause.positives]
        atom_vars = [tuple((i, t.name) for i, t in enumerate(atom.args) if isinstance(t, n.Var))
                     for atom in clause.positives]
        comparisons = [lit for lit in clause.body if isinstance(lit, n.Comparison)]
        names: dict[str, str] = {}     # variable -> its local in the generated code
        namespace: dict[str, object] = {"negate": arith.negate}
        lines = ["def instantiate(premises):"]
        for k, atom in enumerate(atom_vars):
            if atom:
                lines.append(f"    p{k} = premises[{k}]")
            for position, name in atom:
                if name not in names:
                    names[name] = f"v{len(names)}"
                    lines.append(f"    {names[name]} = p{k}[{position}]")

        def constant(value) -> str:
            local = f"c{len(namespace)}"
            namespace[local] = value
            return local

        def code(term: n.Term) -> str:
            if isinstance(term, n.Const):
                return constant(term.value)
            if isinstance(term, n.Var):
                return names[term.name]
            if isinstance(term, n.Negate):
                return f"negate({code(term.operand)})"
            local = f"op{len(namespace)}"
            namespace[local] = arith.BINARY[term.op]
            left, right = code(term.left), code(term.right)
            if term.op in _INLINE and left.isidentifier() and right.isidentifier():
                # Two integers take Python's operator, as the checked one would apply it; anything
                # else goes to the checked one, which raises as evaluation did.
                return f"({left} {_INLINE[term.op]} {right} if type({left}) is int is type({right}) " \
                       f"else {local}({left}, {right}))"
            return f"{local}({left}, {right})"

        # The equations that bind a variable, in an order where each one's source is bound.
        pending = [c for c in comparisons if c.op == "="]
        changed = True
        while changed:
            changed = False
            for lit in list(pending):
                for target, source in ((lit.left, lit.right), (lit.right, lit.left)):
                    if isinstance(target, n.Var) and target.name not in names and \
                            all(v in names for v in n.variables(source)):
                        value = code(source)
                        names[target.name] = f"v{len(names)}"
                        lines.append(f"    {names[target.name]} = {value}")
                        pending.remove(lit)
                        changed = True
                        break
        subst = [f"({constant(name)}, {names[name]})" for name in clause.variables() if name in names]
        checks = [f"({constant(c.op)}, {code(c.left)}, {code(c.right)})" for c in comparisons]
        lines.append(f"    return ({', '.join(subst)}{',' * bool(subst)}), ({', '.join(checks)}{',' * bool(checks)})")
        exec(compile("\n".join(lines) + "\n", f"<proof steps of rule {clause.id}>", "exec"), namespace)
        self.instantiate = namespace["instantiate"]
