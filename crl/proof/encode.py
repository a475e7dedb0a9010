"""Proofs -> proof.json (format version 1, docs/proof-format.md), readable text, and Graphviz.

Owns: encoding a program's rules as structured data with its sha256 digest, encoding a
`Proof` with the axioms and negated extensions it relies on, the text and dot renderings,
and `compare_program` (does a proof's embedded program equal a given one?).

Also owns the cache of each program's encoded rules and their digest, kept here (not on the
program) while the program lives: a program's rules do not change once it is built.

Invariant: nothing here decides validity; the checker (crl/checker) re-derives everything
from the JSON alone. The digest is sha256 of the canonical JSON of "program":
sorted keys, no whitespace, UTF-8.
"""

from __future__ import annotations

import hashlib
import json
import weakref

from crl import collector
from crl.errors import EvaluationError, plural
from crl.program import Program
from crl.program.arith import INT_LIMIT, MAX_DIGITS
from crl.program.clauses import Clause
from crl.syntax import nodes as n

FORMAT = "crl-proof"
VERSION = 1

_UNARY = {"neg"}


def term_json(term: n.Term):
    if isinstance(term, n.Const):
        return term.value
    if isinstance(term, n.Var):
        return {"var": term.name}
    if isinstance(term, n.Negate):
        return {"op": "neg", "args": [term_json(term.operand)]}
    return {"op": term.op, "args": [term_json(term.left), term_json(term.right)]}


def literal_json(lit: n.Literal) -> dict:
    if isinstance(lit, n.Atom):
        return {"kind": "atom", "pred": lit.pred, "args": [term_json(a) for a in lit.args]}
    if isinstance(lit, n.Negation):
        return {"kind": "not", "pred": lit.atom.pred, "args": [term_json(a) for a in lit.atom.args]}
    return {"kind": "cmp", "op": lit.op, "left": term_json(lit.left), "right": term_json(lit.right)}


def rule_json(clause: Clause) -> dict:
    span = clause.span
    return {
        "id": clause.id,
        "text": clause.text or str(clause),
        "source": span.to_json() if span else {"file": "<generated>", "line": 0, "col": 0},
        "head": {"pred": clause.head.pred, "args": [term_json(a) for a in clause.head.args]},
        "body": [literal_json(lit) for lit in clause.body],
    }


_ENCODED: weakref.WeakKeyDictionary[Program, dict] = weakref.WeakKeyDictionary()  # program -> its "program" JSON
_DIGESTS: weakref.WeakKeyDictionary[Program, str] = weakref.WeakKeyDictionary()   # program -> its sha256


def program_json(program: Program) -> dict:
    """A program's rules as the proof format's "program" object; shared, so copy it before editing."""
    cached = _ENCODED.get(program)
    if cached is None:
        cached = _ENCODED[program] = {"rules": [rule_json(clause) for clause in program.rules]}
    return cached


def canonical(value) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode("utf-8")


def digest(program_data: dict) -> str:
    return hashlib.sha256(canonical(program_data)).hexdigest()


def program_digest(program: Program) -> str:
    cached = _DIGESTS.get(program)
    if cached is None:
        cached = _DIGESTS[program] = digest(program_json(program))
    return cached


def fact_json(pred: str, args: tuple) -> dict:
    return {"pred": pred, "args": list(args)}


def _extensions(proof) -> dict[str, list]:
    """The complete input extension of each predicate a used rule negates, and of its cone if derived."""
    program = proof.model.program
    derived = program.derived()
    used = {id(clause): clause for clause in proof.clauses()}  # by identity: a clause hashes its syntax tree
    used.pop(id(None), None)
    negated = {lit.atom.pred for clause in used.values() for lit in clause.body if isinstance(lit, n.Negation)}
    needed = set()
    for pred in negated:
        needed |= program.strata.cone([pred]) if pred in derived else {pred}
    return {pred: sorted((list(row) for row in program.facts.get(pred, ())), key=_sort_key)
            for pred in sorted(needed)}


def _sort_key(row):
    return [(0, v, "") if type(v) is int else (1, 0, v) for v in row]


def proof_json(proof, program: bool = True) -> dict:
    """The proof as a `crl-proof` document (docs/proof-format.md). Built with the cyclic collector
    paused (crl/collector.py): a dict per node, none in a cycle, next to a model of millions of tuples.
    `program=False` leaves out "program" and "program_sha256" (neither encoded nor hashed), for a bundle
    that carries the program its proofs share once."""
    with collector.paused():
        return _proof_json(proof, program)


def _proof_json(proof, with_program: bool = True) -> dict:
    program = proof.model.program
    nodes, axioms = [], {}
    for i, (pred, args, clause, premises, subst, checks) in enumerate(proof.instances()):
        fact = {"pred": pred, "args": list(args)}
        if clause is None:
            nodes.append({"id": i, "fact": fact, "axiom": True})
            axioms[(pred, args)] = fact
        else:
            subst = dict(subst)
            _carried(args, clause, subst.values(), checks)
            nodes.append({
                "id": i, "fact": fact, "rule": clause.id, "subst": subst,
                "premises": list(premises),
                "checks": [{"op": op, "left": left, "right": right} for op, left, right in checks],
            })
    head = {"format": FORMAT, "version": VERSION, "goal": fact_json(proof.goal.pred, proof.goal.args)}
    if with_program:  # the cache is the program's; a caller may edit its copy
        head |= {"program": _copied(program_json(program)), "program_sha256": program_digest(program)}
    return head | {
        "axioms": list(axioms.values()),
        "extensions": _extensions(proof),
        "nodes": nodes,
    }


def proof_file_text(data: dict) -> str:
    """A proof.json document as a file: a line per top-level key, and under it a line per axiom,
    node, rule or extension, each written compactly by json's C encoder.

    Big proofs are written this way rather than with `indent`, which json encodes in pure Python at
    several times the cost (crl plan writes proofs of tens of thousands of nodes). Any JSON
    reader reads it, and a node is one line to grep or diff.

    >>> print(proof_file_text({"goal": {"pred": "p", "args": []}, "program": {"rules": [{"id": 0}]},
    ...                        "extensions": {}, "nodes": [{"id": 0}, {"id": 1}]}), end="")
    {
     "goal": {"pred": "p", "args": []},
     "program": {
      "rules": [
       {"id": 0}
      ]
     },
     "extensions": {},
     "nodes": [
      {"id": 0},
      {"id": 1}
     ]
    }
    """
    encode = _compact_encoder()

    def lines(items, pad: str) -> str:
        return "\n" + ",\n".join(pad + item for item in items) + "\n" + pad[:-1]

    def entry(value, pad: str) -> str:
        if type(value) is list and value and (len(pad) == 1 or type(value[0]) is dict):
            return "[" + lines(map(encode, value), pad + " ") + "]"
        if type(value) is dict and value and len(pad) == 1 and all(type(v) is list for v in value.values()):
            return "{" + lines((f"{encode(k)}: {entry(v, pad + ' ')}" for k, v in value.items()), pad + " ") + "}"
        return encode(value)

    return "{" + lines((f"{encode(key)}: {entry(value, ' ')}" for key, value in data.items()), " ") + "}\n"


def _compact_encoder():
    """`json.JSONEncoder(ensure_ascii=False, check_circular=False).encode`, with json's C encoder made
    once rather than once per value, as `encode` makes it: a proof file encodes a value per node."""
    plain = json.JSONEncoder(ensure_ascii=False, check_circular=False)
    make = getattr(json.encoder, "c_make_encoder", None)
    if make is None:  # a Python without json's C accelerator
        return plain.encode
    # The arguments JSONEncoder.iterencode passes (CPython 3.11-3.13); a Python whose private
    # signature differs, or whose encoder writes otherwise, gets the public encoder instead.
    probe = {"a": [1, -2, "é\n\"", None, True], "": {}}
    try:
        run = make(None, plain.default, json.encoder.encode_basestring, None, plain.key_separator,
                   plain.item_separator, False, False, True)
        if "".join(run(probe, 0)) != plain.encode(probe):
            return plain.encode
    except Exception:
        return plain.encode
    return lambda value: "".join(run(value, 0))


def _copied(data):
    """A copy of JSON data (dicts, lists, and immutable scalars), several times faster than a deep copy."""
    if type(data) is dict:
        return {key: _copied(value) for key, value in data.items()}
    if type(data) is list:
        return [_copied(value) for value in data]
    return data


_BELOW_LIMIT = -INT_LIMIT  # negated once: it has thousands of digits, and every value of every step is compared


def _carried(args: tuple, clause: Clause, bound, checks: tuple) -> None:
    """Refuse a step whose values a proof cannot carry: evaluation stops integers that outgrow the
    format as they are derived (crl/engine/evaluate.py), but a rule's intermediate values, such as Y in
    `m(Z) :- n(X), Y = X * X, Z = Y mod 7.`, are only met here. `bound`: the values of its substitution."""
    values = [*args, *bound]
    for _, left, right in checks:
        values += left, right
    try:
        if not values or _BELOW_LIMIT < min(values) and max(values) < INT_LIMIT:
            return  # the common case, all integers in range, compared in C
    except TypeError:  # symbols among them: each integer on its own
        pass
    for value in values:
        if type(value) is int and not _BELOW_LIMIT < value < INT_LIMIT:
            raise EvaluationError(f"a step of the proof by the rule {clause.text or clause} holds an integer of more "
                                  f"than {MAX_DIGITS} digits, more than a proof can carry", clause.span,
                                  code="integer_too_large",
                                  hint="keep intermediate values small, e.g. reduce them with mod before they grow")


def _subst_text(node) -> str:
    return ", ".join(f"{name} = {n.format_value(value)}" for name, value in node.subst
                     if not (name.startswith("_") and name[1:].isdigit()))


def proof_text(proof) -> str:
    """An indented derivation, goal first; a subproof shown once, then referred to by its number."""
    shown: set[int] = set()
    heights = proof.heights()
    lines = [f"proof of {proof.goal.fact}: {plural(proof.steps, 'step')}, {plural(proof.axioms, 'axiom')}, "
             f"height {heights[-1]}"]
    stack: list[tuple[int, int]] = [(len(proof.nodes) - 1, 0)]
    while stack:
        i, depth = stack.pop()
        node = proof.nodes[i]
        pad = "  " * depth
        label = f"{pad}[{i}] {node.fact}"
        if i in shown:
            lines.append(f"{label}  (shown above)")
            continue
        shown.add(i)
        if node.clause is None:
            lines.append(f"{label}  (axiom)")
            continue
        lines.append(f"{label}")
        lines.append(f"{pad}    by {node.clause.text or node.clause}  ({node.clause.where})")
        if subst := _subst_text(node):
            lines.append(f"{pad}    with {subst}")
        comparisons = [lit for lit in node.clause.body if isinstance(lit, n.Comparison)]
        for lit, (op, left, right) in zip(comparisons, node.checks):
            lines.append(f"{pad}    check {lit}: {n.format_value(left)} {op} {n.format_value(right)}")
        for lit in node.clause.body:
            if isinstance(lit, n.Negation):
                lines.append(f"{pad}    absent {_ground_negation(lit, dict(node.subst))}")
        for premise in reversed(node.premises):
            stack.append((premise, depth + 1))
    return "\n".join(lines) + "\n"


def _ground_negation(lit: n.Negation, subst: dict) -> str:
    parts = []
    for a in lit.atom.args:
        if isinstance(a, n.Var):
            parts.append(n.format_value(subst[a.name]) if a.name in subst else "_")
        else:
            parts.append(str(a))
    return f"{lit.atom.pred}({','.join(parts)})" if parts else lit.atom.pred


def proof_dot(proof) -> str:
    """The DAG in Graphviz dot: premises point to what they prove; axioms are boxes."""
    out = ["digraph proof {", "  rankdir=BT;", '  node [fontname="monospace"];']
    for i, node in enumerate(proof.nodes):
        label = json.dumps(node.fact)
        shape = "box" if node.clause is None else "ellipse"
        extra = ", penwidth=2" if i == len(proof.nodes) - 1 else ""
        out.append(f"  n{i} [label={label}, shape={shape}{extra}];")
        for premise in node.premises:
            out.append(f'  n{premise} -> n{i} [label="r{node.clause.id}"];')
    out.append("}")
    return "\n".join(out) + "\n"


def _term_node(term) -> n.Term:
    if not isinstance(term, dict):
        return n.Const(term)
    if "var" in term:
        return n.Var(term["var"])
    args = [_term_node(a) for a in term["args"]]
    return n.Negate(args[0]) if term["op"] == "neg" else n.Binary(term["op"], args[0], args[1])


def rule_text(rule: dict) -> str:
    """A proof's rule as crl text, rendered from its structure: its `text` is checked by no one, so never shown.

    >>> rule_text({"head": {"pred": "p", "args": [{"var": "X"}]}, "body": [
    ...     {"kind": "not", "pred": "q", "args": [{"var": "X"}, "New York"]},
    ...     {"kind": "cmp", "op": "<", "left": {"var": "X"}, "right": {"op": "+", "args": [1, 2]}}]})
    'p(X) :- not q(X, "New York"), X < 1 + 2.'
    """
    def literal(lit: dict) -> n.Literal:
        if lit["kind"] == "cmp":
            return n.Comparison(lit["op"], _term_node(lit["left"]), _term_node(lit["right"]))
        atom = n.Atom(lit["pred"], tuple(_term_node(a) for a in lit["args"]))
        return n.Negation(atom) if lit["kind"] == "not" else atom

    head = n.Atom(rule["head"]["pred"], tuple(_term_node(a) for a in rule["head"]["args"]))
    return str(Clause(0, head, tuple(literal(lit) for lit in rule["body"])))


def _structure(rule: dict):
    return canonical({"head": rule.get("head"), "body": rule.get("body")})


def compare_program(data, program: Program) -> str | None:
    """Why the proof's embedded program is not `program`, or None when it is."""
    if isinstance(data, (str, bytes)):
        data = json.loads(data)
    embedded = [_structure(rule) for rule in data["program"]["rules"]]
    given = [_structure(rule) for rule in program_json(program)["rules"]]
    if sorted(embedded) != sorted(given):
        missing = [r for r in program_json(program)["rules"] if _structure(r) not in set(embedded)]
        extra = [r for r in data["program"]["rules"] if _structure(r) not in set(given)]
        if extra:
            return f"the proof's rule {rule_text(extra[0])!r} is not in the given program"
        if missing:
            return f"the given program's rule {rule_text(missing[0])!r} ({missing[0]['source']['file']}:" \
                   f"{missing[0]['source']['line']}) is not in the proof's program"
        return "the proof's rules differ from the given program's (repeated rules)"
    for fact in data["axioms"]:
        row = tuple(fact["args"])
        if row not in program.facts.get(fact["pred"], set()):
            return f"axiom {n.format_fact(fact['pred'], row)} is not a fact of the given program"
    for pred, rows in data.get("extensions", {}).items():
        if {tuple(r) for r in rows} != program.facts.get(pred, set()):
            return f"the proof's extension of {pred} is not the given program's facts of {pred}"
    return None
