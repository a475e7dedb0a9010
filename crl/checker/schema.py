"""Reading proof.json (format "crl-proof", version 1) into plain, validated, frozen data.

Owns: the shape of a proof (which fields exist and their types), the canonical JSON its program digest is taken
of, and the limits that keep a hostile file from exhausting the checker (expression depth, integer size).
Does not own: what a proof means; that is the kernel's.

Invariant: `read` either returns a `Proof` in which every field has the type the kernel expects, every rule's and
node's id equals its index, and every string is valid Unicode, or raises `ProofFormatError` whose message starts
with the JSON path at fault (``nodes[3].premises[0]: expected a node id (integer), got "x"``). Nothing in the input
is executed: it is JSON text, or the dict `json.loads` made of it.
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass

FORMAT = "crl-proof"
VERSION = 1
BUNDLE = "crl-proof-bundle"
SUPPORTED = f'this checker reads format "{FORMAT}" version {VERSION}'
MAX_DEPTH = 100
# Python's default limit for int <-> str conversion: an integer this large cannot be read from or written to JSON.
MAX_DIGITS = 4300
INT_LIMIT = 10**MAX_DIGITS

# Tuples, not sets: `x in tuple` compares, so an unhashable value from a hostile file is simply not found.
BINARY_OPS = ("+", "-", "*", "/", "mod", "band", "bor", "bxor", "bshl", "bshr")
UNARY_OPS = ("neg",)
CMP_OPS = ("=", "!=", "<", "<=", ">", ">=")
_SHA256 = re.compile(r"[0-9a-f]{64}")
_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class ProofFormatError(ValueError):
    """The input is not a readable proof.json v1; the message names the JSON path at fault."""


@dataclass(frozen=True)
class Var:
    name: str


@dataclass(frozen=True)
class Op:
    op: str
    args: tuple  # of terms: int | str | Var | Op


@dataclass(frozen=True)
class Fact:
    pred: str
    args: tuple  # of constants: int | str


@dataclass(frozen=True)
class Atom:
    """A rule's head (args may be expressions) or a body atom (args are constants and variables)."""

    pred: str
    args: tuple
    negated: bool = False


@dataclass(frozen=True)
class Cmp:
    op: str
    left: object
    right: object


@dataclass(frozen=True)
class Rule:
    id: int
    text: str
    head: Atom
    body: tuple  # of Atom | Cmp, in program order


@dataclass(frozen=True)
class Check:
    op: str
    left: int | str
    right: int | str


@dataclass(frozen=True)
class AxiomNode:
    id: int
    fact: Fact


@dataclass(frozen=True, eq=False)
class RuleNode:
    id: int
    fact: Fact
    rule: int
    subst: dict  # variable name -> constant
    premises: tuple  # of node ids
    checks: tuple  # of Check


@dataclass(frozen=True, eq=False)
class Proof:
    goal: Fact
    program: dict  # the value of "program" exactly as read, for the digest
    program_sha256: str
    rules: tuple  # of Rule
    axioms: frozenset  # of Fact
    extensions: dict  # predicate -> frozenset of argument tuples
    nodes: tuple  # of AxiomNode | RuleNode


def canonical_json(value) -> bytes:
    """The canonical JSON of a value, as the program digest is defined.

    >>> canonical_json({"rules": [], "a": "é"})
    b'{"a":"\\xc3\\xa9","rules":[]}'
    """
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=False).encode("utf-8")


def program_digest(program) -> str:
    """The hex sha256 of the canonical JSON of a proof's "program" value.

    >>> program_digest({"rules": []})[:12]
    'da506c8a9c8a'
    """
    return hashlib.sha256(canonical_json(program)).hexdigest()


def read(data) -> Proof:
    """Validate a proof given as JSON text (str or bytes) or as the dict `json.loads` returns.

    >>> read('{"format": "crl-proof", "version": 2}')
    Traceback (most recent call last):
    crl.checker.schema.ProofFormatError: version: unsupported version 2 (this checker reads format "crl-proof" version 1)
    """
    if isinstance(data, (str, bytes, bytearray)):
        data = parse_json(data)
    elif not isinstance(data, dict):
        raise TypeError(f"expected a dict or JSON text, got {type(data).__name__}; use check_file for a path")
    return _proof(data)


def parse_json(text) -> object:
    """`json.loads`, with every way it can fail (and duplicate keys) turned into ProofFormatError."""
    try:
        return json.loads(text, object_pairs_hook=_object_without_duplicates, parse_int=_parse_int)
    except RecursionError:
        raise ProofFormatError("not valid JSON: arrays or objects nested too deeply") from None
    except ValueError as err:  # JSONDecodeError, UnicodeDecodeError, the int-string conversion limit, duplicates
        raise ProofFormatError(f"not valid JSON: {err}") from None


def _parse_int(digits: str) -> int:
    # Checked before conversion, which is quadratic in the length and limited by Python only by default.
    if len(digits) > MAX_DIGITS and len(digits.lstrip("-")) > MAX_DIGITS:
        raise ValueError(f"an integer has more than {MAX_DIGITS} digits")
    return int(digits)


def _object_without_duplicates(pairs: list) -> dict:
    out = dict(pairs)
    if len(out) < len(pairs):
        seen = set()
        for key, _ in pairs:
            if key in seen:
                raise ValueError(f"duplicate key {_describe(key)} in an object")
            seen.add(key)
    return out


def _proof(data) -> Proof:
    if not isinstance(data, dict):
        raise ProofFormatError(f"expected a JSON object at the top level, got {_describe(data)}")
    for name in ("format", "version"):
        if name not in data:
            raise ProofFormatError(f'top level: missing field "{name}" ({SUPPORTED})')
    if data["format"] != FORMAT:
        raise ProofFormatError(f'format: expected "{FORMAT}", got {_describe(data["format"])} ({SUPPORTED})')
    if type(data["version"]) is not int or data["version"] != VERSION:
        raise ProofFormatError(f"version: unsupported version {_describe(data['version'])} ({SUPPORTED})")
    _fields(data, "", ("format", "version", "goal", "program", "program_sha256", "axioms", "extensions", "nodes"))
    program = _fields(data["program"], "program", ("rules",))
    rules = tuple(_rule(value, f"program.rules[{i}]", i) for i, value in _items(program["rules"], "program.rules"))
    sha = data["program_sha256"]
    if type(sha) is not str or not _SHA256.fullmatch(sha):
        raise ProofFormatError(f"program_sha256: expected a sha256 digest (64 lowercase hex digits), got "
                               f"{_describe(sha)}")
    extensions = _fields(data["extensions"], "extensions", ())
    arities = _arities(rules)
    for pred, tuples in extensions.items():
        for i, args in _items(tuples, _key("extensions", pred)):
            if isinstance(args, list) and pred in arities and len(args) != arities[pred]:
                raise ProofFormatError(f"{_key('extensions', pred)}[{i}]: {len(args)} arguments, but the rules use "
                                       f"{pred} with {arities[pred]}")
    return Proof(
        goal=_fact(data["goal"], "goal"),
        program=program,
        program_sha256=sha,
        rules=rules,
        axioms=frozenset([_fact(value, ("axioms", i)) for i, value in _items(data["axioms"], "axioms")]),
        extensions={_name(pred, "extensions", "a predicate name"): _extension(tuples, _key("extensions", pred))
                    for pred, tuples in extensions.items()},
        nodes=tuple([_node(value, ("nodes", i), i) for i, value in _items(data["nodes"], "nodes")]),
    )


def _arities(rules: tuple) -> dict:
    """The number of arguments each predicate has where the rules use it (the first use, if they disagree)."""
    arities: dict = {}
    for rule in rules:
        for atom in (rule.head, *(lit for lit in rule.body if isinstance(lit, Atom))):
            arities.setdefault(atom.pred, len(atom.args))
    return arities


def _rule(value, path: str, index: int) -> Rule:
    _fields(value, path, ("id", "text", "source", "head", "body"))
    _id(value["id"], f"{path}.id", index, "a rule")
    source = _fields(value["source"], f"{path}.source", ("file", "line", "col"))
    _string(source["file"], f"{path}.source.file", "a file name")
    _natural(source["line"], f"{path}.source.line", "a line number")
    _natural(source["col"], f"{path}.source.col", "a column number")
    head = _fields(value["head"], f"{path}.head", ("pred", "args"))
    return Rule(
        id=index,
        text=_string(value["text"], f"{path}.text", "the rule's text"),
        head=Atom(_name(head["pred"], f"{path}.head.pred", "a predicate name"),
                  tuple(_term(arg, f"{path}.head.args[{i}]") for i, arg in _items(head["args"], f"{path}.head.args"))),
        body=tuple(_literal(lit, f"{path}.body[{i}]") for i, lit in _items(value["body"], f"{path}.body")),
    )


def _literal(value, path: str) -> Atom | Cmp:
    if not isinstance(value, dict):
        raise ProofFormatError(f"{path}: expected a literal (an object), got {_describe(value)}")
    kind = value.get("kind")
    if kind in ("atom", "not"):
        _fields(value, path, ("kind", "pred", "args"))
        args = tuple(_argument(arg, f"{path}.args[{i}]") for i, arg in _items(value["args"], f"{path}.args"))
        return Atom(_name(value["pred"], f"{path}.pred", "a predicate name"), args, negated=kind == "not")
    if kind == "cmp":
        _fields(value, path, ("kind", "op", "left", "right"))
        if value["op"] not in CMP_OPS:
            raise ProofFormatError(f"{path}.op: expected one of = != < <= > >=, got {_describe(value['op'])}")
        return Cmp(value["op"], _term(value["left"], f"{path}.left"), _term(value["right"], f"{path}.right"))
    got = _describe(kind) if "kind" in value else "no kind field"
    raise ProofFormatError(f'{path}.kind: expected "atom", "not" or "cmp", got {got}')


def _argument(value, path: str):
    """A body atom's argument: a constant or a variable, never an expression."""
    if isinstance(value, dict) and set(value) == {"var"}:
        return _term(value, path)
    if type(value) in (int, str):
        return _constant(value, path)
    raise ProofFormatError(f'{path}: expected a constant or {{"var": NAME}}, got {_describe(value)}')


def _term(value, path: str, depth: int = 0, root: str = ""):
    if type(value) in (int, str):
        return _constant(value, path)
    if isinstance(value, dict) and "var" in value:
        _fields(value, path, ("var",))
        return Var(_name(value["var"], f"{path}.var", "a variable name"))
    if isinstance(value, dict) and "op" in value:
        _fields(value, path, ("op", "args"))
        op = value["op"]
        arity = 2 if op in BINARY_OPS else 1 if op in UNARY_OPS else None
        if arity is None:
            raise ProofFormatError(f"{path}.op: expected one of + - * / mod band bor bxor bshl bshr neg, got "
                                   f"{_describe(op)}")
        args = _list(value["args"], f"{path}.args")
        if len(args) != arity:
            raise ProofFormatError(f"{path}.args: {op} takes {arity} argument{'s' if arity > 1 else ''}, got "
                                   f"{len(args)}")
        if depth >= MAX_DEPTH:
            raise ProofFormatError(f"{root}: expression nested deeper than {MAX_DEPTH} levels")
        return Op(op, tuple(_term(arg, f"{path}.args[{i}]", depth + 1, root or path) for i, arg in enumerate(args)))
    raise ProofFormatError(f'{path}: expected a term (a constant, {{"var": NAME}} or {{"op": OP, "args": [...]}}), '
                           f"got {_describe(value)}")


def _node(value, path, index: int) -> AxiomNode | RuleNode:
    if isinstance(value, dict) and "axiom" in value:
        if value["axiom"] is not True:
            raise ProofFormatError(f"{_at(path)}.axiom: expected true, got {_describe(value['axiom'])}")
        _fields(value, path, ("id", "fact", "axiom"))
        _id(value["id"], (path, ".id"), index, "a node")
        return AxiomNode(index, _fact(value["fact"], (path, ".fact")))
    _fields(value, path, ("id", "fact", "rule", "subst", "premises", "checks"))
    _id(value["id"], (path, ".id"), index, "a node")
    at, premises, checks = (path, ".subst"), (path, ".premises"), (path, ".checks")
    subst = _fields(value["subst"], at, ())
    return RuleNode(
        id=index,
        fact=_fact(value["fact"], (path, ".fact")),
        rule=_natural(value["rule"], (path, ".rule"), "a rule id"),
        subst={_name(var, at, "a variable name"): _constant(const, (at, (var,))) for var, const in subst.items()},
        premises=tuple([_natural(p, (premises, i), "a node id") for i, p in _items(value["premises"], premises)]),
        checks=tuple([_check(c, (checks, i)) for i, c in _items(value["checks"], checks)]),
    )


def _check(value, path) -> Check:
    _fields(value, path, ("op", "left", "right"))
    if value["op"] not in CMP_OPS:
        raise ProofFormatError(f"{_at(path)}.op: expected one of = != < <= > >=, got {_describe(value['op'])}")
    return Check(value["op"], _constant(value["left"], (path, ".left")), _constant(value["right"], (path, ".right")))


def _fact(value, path) -> Fact:
    _fields(value, path, ("pred", "args"))
    args = (path, ".args")
    return Fact(_name(value["pred"], (path, ".pred"), "a predicate name"),
                tuple([_constant(arg, (args, i)) for i, arg in _items(value["args"], args)]))


def _extension(value, path) -> frozenset:
    return frozenset([tuple([_constant(arg, ((path, i), j)) for j, arg in _items(args, (path, i))])
                      for i, args in _items(value, path)])


def _constant(value, path) -> int | str:
    if type(value) is str:
        return _string(value, path, "a constant")
    if type(value) is not int:
        raise ProofFormatError(f"{_at(path)}: expected a constant (integer or string), got {_describe(value)}")
    if not -INT_LIMIT < value < INT_LIMIT:
        raise ProofFormatError(f"{_at(path)}: integer has more than {MAX_DIGITS} digits")
    return value


def _fields(value, path, fields: tuple) -> dict:
    """`value` as an object with exactly `fields`; `()` means any string keys (extensions, subst)."""
    if not isinstance(value, dict):
        raise ProofFormatError(f"{_at(path) or 'top level'}: expected an object, got {_describe(value)}")
    for name in fields:
        if name not in value:
            raise ProofFormatError(f'{_at(path) or "top level"}: missing field "{name}"')
    if fields and len(value) != len(fields):  # then some key is not among the fields
        for key in value:
            if key not in fields:
                raise ProofFormatError(f"{_at(path) or 'top level'}: unexpected field {_describe(key)}")
    return value


def _items(value, path):
    return enumerate(_list(value, path))


def _list(value, path) -> list:
    if not isinstance(value, list):
        raise ProofFormatError(f"{_at(path)}: expected a list, got {_describe(value)}")
    return value


def _id(value, path, index: int, what: str) -> None:
    if _natural(value, path, "an id") != index:
        raise ProofFormatError(f"{_at(path)}: expected {index} ({what}'s id is its index), got {_describe(value)}")


def _natural(value, path, what: str) -> int:
    if type(value) is not int:
        raise ProofFormatError(f"{_at(path)}: expected {what} (integer), got {_describe(value)}")
    if value < 0:
        raise ProofFormatError(f"{_at(path)}: expected {what} (integer >= 0), got {_describe(value)}")
    if value >= INT_LIMIT:
        raise ProofFormatError(f"{_at(path)}: integer has more than {MAX_DIGITS} digits")
    return value


def _name(value, path, what: str) -> str:
    if type(value) is not str or not value:
        raise ProofFormatError(f"{_at(path)}: expected {what} (non-empty string), got {_describe(value)}")
    return _string(value, path, what)


def _string(value, path, what: str) -> str:
    if type(value) is not str:
        raise ProofFormatError(f"{_at(path)}: expected {what} (string), got {_describe(value)}")
    if value.isascii():  # cheap, and ASCII has no surrogates
        return value
    try:
        value.encode("utf-8")
    except UnicodeEncodeError:
        raise ProofFormatError(f"{_at(path)}: string {_describe(value)} is not valid Unicode (a lone surrogate)") \
            from None
    return value


def _at(path) -> str:
    """A JSON path as messages print it. The readers of nodes, where speed matters, pass it unbuilt, since it is
    needed only when something is wrong: as a pair (parent path, step), the step a field (".fact"), an index
    (3, printed [3]) or an object key in a 1-tuple (printed as `_key` prints it).

    >>> _at(((("nodes", 3), ".subst"), ("X",))), _at((("nodes", 3), ".subst")), _at("goal")
    ('nodes[3].subst.X', 'nodes[3].subst', 'goal')
    """
    if type(path) is str:
        return path
    parent, step = path
    if type(step) is int:
        return f"{_at(parent)}[{step}]"
    if type(step) is tuple:
        return _key(_at(parent), step[0])
    return _at(parent) + step


def _key(path: str, key) -> str:
    if type(key) is str and _KEY.fullmatch(key):
        return f"{path}.{key}"
    return f"{path}[{_describe(key)}]"


def _describe(value) -> str:
    """A short, one-line, printable rendering of a JSON value for an error message."""
    if value is True or value is False or value is None:
        return json.dumps(value)
    if type(value) is int:
        return str(value) if -10**40 < value < 10**40 else "a very large integer"
    if type(value) is float:
        return repr(value)
    if type(value) is str:
        return json.dumps(value[:40]) + ("…" if len(value) > 40 else "")
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    return f"a Python {type(value).__name__}"


def bundle_proofs(data: dict) -> list:
    """The proofs of a `crl-proof-bundle` document (docs/proof-format.md, Bundles), each still to be checked."""
    proofs = data.get("proofs")
    if data.get("version") != 1 or not isinstance(proofs, list) or not proofs:
        raise ProofFormatError(f'a {BUNDLE} needs "version": 1 and a non-empty list "proofs"')
    for i, proof in enumerate(proofs):
        if not isinstance(proof, dict):
            raise ProofFormatError(f"proofs[{i}]: expected a JSON object, a crl-proof")
    if data.get("kind") == "contingent":
        proofs = _shared_program(data, proofs)
        _contingent(data, proofs)
    return proofs


def _shared_program(data: dict, proofs: list) -> list:
    """A contingent bundle's proofs made whole: one without `program` and `program_sha256` has the bundle's."""
    if "program" not in data and "program_sha256" not in data:
        return proofs
    if not isinstance(data.get("program"), dict) or not isinstance(data.get("program_sha256"), str):
        raise ProofFormatError(f'a {BUNDLE} shares "program" (an object) and "program_sha256" (a string) together')
    shared = {"program": data["program"], "program_sha256": data["program_sha256"]}
    out = []
    for i, proof in enumerate(proofs):
        if ("program" in proof) != ("program_sha256" in proof):
            raise ProofFormatError(f'proofs[{i}]: has one of "program" and "program_sha256" without the other')
        out.append(proof if "program" in proof else proof | shared)
    return out


MOVES = ("up", "down", "left", "right")


def _contingent(data: dict, proofs: list) -> None:
    """A contingent plan's tree is a policy, and each world's proof follows the branch of its leaf: the proof's
    complete `follow_move` and `follow_sees` are the branch's moves and observations, its `follow_length` the
    branch's length (docs/proof-format.md, Contingent plans)."""
    branches: dict = {}   # world -> (moves, observation rows)

    def walk(nodes, path, moves, rows, parent):
        if not isinstance(nodes, list) or not nodes:
            raise ProofFormatError(f"{path}: expected a non-empty list of nodes")
        labels, worlds = set(), []
        for i, node in enumerate(nodes):
            at = f"{path}[{i}]"
            if not isinstance(node, dict) or not isinstance(node.get("sees"), list) \
                    or not all(isinstance(row, list) for row in node["sees"]) or type(node.get("goal")) is not bool \
                    or not isinstance(node.get("worlds"), list) or not node["worlds"] \
                    or not all(type(w) is int for w in node["worlds"]):
                raise ProofFormatError(f'{at}: a node has lists "sees" (of lists) and "worlds" (of integers), "goal"')
            label = json.dumps([node["sees"], node["goal"]], sort_keys=True)
            if label in labels:
                raise ProofFormatError(f"{at}: two branches observe the same: the policy would not know which to take")
            labels.add(label)
            worlds += node["worlds"]
            seen = rows | {json.dumps([len(moves), *row]) for row in node["sees"]}
            if node["goal"]:
                for w in node["worlds"]:
                    if w in branches:
                        raise ProofFormatError(f"{at}: world {w} is in two leaves")
                    branches[w] = (moves, seen)
            else:
                if node.get("move") not in MOVES:
                    raise ProofFormatError(f'{at}.move: expected one of {", ".join(MOVES)}')
                walk(node.get("then"), f"{at}.then", moves + [node["move"]], seen, node["worlds"])
        if parent is not None and sorted(worlds) != sorted(parent):
            raise ProofFormatError(f"{path}: the branches' worlds are not their node's worlds")

    walk(data.get("tree"), "tree", [], set(), None)
    entries = data.get("worlds")
    if not isinstance(entries, list) or len(entries) != len(branches):
        raise ProofFormatError('a contingent bundle has one entry in "worlds" per world of its tree')
    for entry in entries:
        world, k = entry.get("world") if isinstance(entry, dict) else None, entry.get("proof") \
            if isinstance(entry, dict) else None
        if world not in branches or type(k) is not int or not 0 <= k < len(proofs):
            raise ProofFormatError(f"a world entry names world {_describe(world)} and proof {_describe(k)}, "
                                   "which are not in the tree")
        moves, rows = branches[world]
        proof = proofs[k]
        extensions = proof.get("extensions") if isinstance(proof.get("extensions"), dict) else {}
        axioms = proof.get("axioms") if isinstance(proof.get("axioms"), list) else []
        made = extensions.get("follow_move")
        observed = extensions.get("follow_sees")
        length = [a.get("args") for a in axioms if isinstance(a, dict) and a.get("pred") == "follow_length"]
        if not isinstance(made, list) or sorted(map(json.dumps, made)) != sorted(json.dumps([i, m]) for i, m in
                                                                                   enumerate(moves)) \
                or not isinstance(observed, list) or sorted(map(json.dumps, observed)) != sorted(rows) \
                or length != [[len(moves)]]:
            raise ProofFormatError(f"the proof of world {world} does not follow its branch of the tree "
                                   "(its moves, observations or length differ)")
