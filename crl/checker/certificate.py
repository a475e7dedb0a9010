"""Certificates for the answers a proof cannot show: "not derivable" and "the shortest derivation has depth L".

Owns: reading a certificate (format "crl-certificate", docs/proof-format.md, "Certificates") and deciding it.
A certificate embeds the program (with the same digest as a proof) and the complete input facts of every predicate
of the goal's dependency cone; what it claims depends on its kind:

  * "not-derivable": no fact matching the goal is in the perfect model. The certificate lists, for every derived
    predicate of the cone, a set of facts containing its input facts and closed under every rule: each rule
    instance over listed facts yields a listed fact, negated atoms judged against the exact model. A closed set is
    a superset of the least model, so the goal, absent from it, is absent from the model. A superset is not enough
    under negation (a larger predicate makes more negations false), so every derived predicate that a rule of the
    cone negates, with its own cone, is recomputed by `evaluate.Models`, and its listed facts must equal the
    result.
  * "segments": shortest certificates of a chained plan, each starting where the previous one ended.
  * "shortest": the goal first follows at depth L of a state predicate S (in a plan: the number of moves). The
    certificate lists S's breadth-first layers 0..L-1; the checker recomputes every layer from the previous one
    with S's own rules and compares, checks that the goal does not follow from layers 0..L-1, and that it follows
    once layer L (which it computes) is added. The predicates S's rules read are recomputed exactly.

Both checks are a constant number of joins per rule over the listed facts, written with the evaluator's own
`_Plan`; nothing is searched for beyond those joins.
"""

from __future__ import annotations

from dataclasses import dataclass

from crl.checker import evaluate
from crl.checker.evaluate import Models, Relation, _Plan, match
from crl.checker.schema import (_SHA256, Atom, ProofFormatError, _argument, _extension, _fields, _items, _name,
                                _natural, _rule, program_digest)
from crl.checker.terms import Reject, render_atom, render_const, render_name, render_term, value

FORMAT = "crl-certificate"
VERSION = 1
KINDS = ("not-derivable", "shortest", "segments")
_COMMON = ("format", "version", "kind", "goal", "program", "program_sha256", "inputs")
_FIELDS = {"not-derivable": _COMMON + ("model",), "shortest": _COMMON + ("state", "length", "layers")}


@dataclass(frozen=True)
class CertificateResult:
    """A verdict on a certificate; `facts` counts the facts it lists (model or layers), `digest` is the sha256 of
    its embedded program as the checker computed it."""

    valid: bool
    message: str
    kind: str
    facts: int
    digest: str
    ends: frozenset = frozenset()  # shortest: the goal facts that first follow at depth L


@dataclass(frozen=True, eq=False)
class Certificate:
    kind: str
    goal: Atom
    program: dict
    program_sha256: str
    rules: tuple
    inputs: dict  # predicate -> frozenset of argument tuples
    model: dict  # not-derivable: derived predicate -> frozenset of tuples
    state: str  # shortest: the state predicate
    layers: tuple  # shortest: tuple of frozensets, layers 0..L-1


@dataclass(frozen=True, eq=False)
class Segments:
    """A chained plan: shortest certificates, each segment starting where the previous one ended."""

    parts: tuple  # of Certificate, each of kind "shortest"


def is_certificate(data) -> bool:
    return isinstance(data, dict) and data.get("format") == FORMAT


def read_certificate(data: dict) -> Certificate | Segments:
    """A certificate from the dict `json.loads` made, validated; ProofFormatError names the JSON path at fault."""
    supported = f'this checker reads format "{FORMAT}" version {VERSION}'
    if type(data.get("version")) is not int or data["version"] != VERSION:
        raise ProofFormatError(f"version: unsupported version {data.get('version')!r} ({supported})")
    kind = data.get("kind")
    if kind not in KINDS:
        raise ProofFormatError(f'kind: expected "not-derivable", "shortest" or "segments", got {kind!r}')
    if kind == "segments":
        _fields(data, "", ("format", "version", "kind", "segments"))
        parts = []
        for i, part in _items(data["segments"], "segments"):
            if not isinstance(part, dict) or part.get("format") != FORMAT or part.get("kind") != "shortest":
                raise ProofFormatError(f'segments[{i}]: expected a certificate of kind "shortest"')
            try:
                parts.append(read_certificate(part))
            except ProofFormatError as err:
                raise ProofFormatError(f"segments[{i}].{err}") from None
        if not parts:
            raise ProofFormatError("segments: expected at least one segment")
        return Segments(tuple(parts))
    _fields(data, "", _FIELDS[kind])
    goal = _fields(data["goal"], "goal", ("pred", "args"))
    program = _fields(data["program"], "program", ("rules",))
    sha = data["program_sha256"]
    if type(sha) is not str or not _SHA256.fullmatch(sha):
        raise ProofFormatError("program_sha256: expected a sha256 digest (64 lowercase hex digits)")
    model, state, layers = {}, "", ()
    if kind == "not-derivable":
        model = _relations(data["model"], "model")
    else:
        state = _name(data["state"], "state", "a predicate name")
        length = _natural(data["length"], "length", "a length")
        layers = tuple(_extension(layer, f"layers[{i}]") for i, layer in _items(data["layers"], "layers"))
        if len(layers) != length:
            raise ProofFormatError(f"layers: expected {length} layers (0..length-1), got {len(layers)}")
    return Certificate(
        kind=kind,
        goal=Atom(_name(goal["pred"], "goal.pred", "a predicate name"),
                  tuple(_argument(arg, f"goal.args[{i}]") for i, arg in _items(goal["args"], "goal.args"))),
        program=program,
        program_sha256=sha,
        rules=tuple(_rule(rule, f"program.rules[{i}]", i) for i, rule in _items(program["rules"], "program.rules")),
        inputs=_relations(data["inputs"], "inputs"),
        model=model,
        state=state,
        layers=layers,
    )


def _relations(value, path: str) -> dict:
    return {_name(pred, path, "a predicate name"): _extension(rows, f"{path}[{pred!r}]")
            for pred, rows in _fields(value, path, ()).items()}


def check_certificate(cert: Certificate | Segments) -> CertificateResult:
    """The verdict on a certificate `read_certificate` returned."""
    if isinstance(cert, Segments):
        return _segments(cert)
    digest = program_digest(cert.program)
    listed = sum(map(len, cert.model.values())) + sum(map(len, cert.layers))
    goal = render_atom(cert.goal.pred, [render_term(arg) for arg in cert.goal.args])
    try:
        if cert.program_sha256 != digest:
            raise Reject(f"the embedded program does not match its digest: program_sha256 is "
                         f"{cert.program_sha256[:12]}… but the program hashes to {digest[:12]}…")
        world = _World(cert)
        if cert.kind == "not-derivable":
            _closed(cert, world)
            claim = f"not derivable: {goal}: {listed} facts of {len(cert.model)} derived predicates closed"
        else:
            ends = _shortest(cert, world)
            claim = (f"shortest: {goal} first follows at depth {len(cert.layers)} of {render_name(cert.state)} "
                     f"({listed} states in layers 0..{len(cert.layers) - 1})")
    except Reject as err:
        return CertificateResult(False, f"invalid: {err}", cert.kind, listed, digest)
    return CertificateResult(True, f"valid: {claim}, program sha256 {digest[:12]}…", cert.kind, listed, digest,
                             frozenset(ends) if cert.kind == "shortest" else frozenset())


def _segments(chain: Segments) -> CertificateResult:
    """Each segment is shortest, and starts in a state where the previous one's goal first holds.

    The segments must share the program's dynamics: the same rules apart from those of their goal predicates,
    and the same input facts of the predicates the state predicate depends on. A later segment's input facts of
    the state predicate are exactly one state: where the previous segment ended (the goal's arguments are read
    as a state)."""
    results, lengths = [], []
    first = chain.parts[0]

    def fail(k: int, message: str) -> CertificateResult:
        listed = sum(r.facts for r in results)
        return CertificateResult(False, f"invalid: segment {k + 1}: {message}", "segments", listed, first.program_sha256)

    def dynamics(cert: Certificate) -> tuple:
        cone = _cone(Models(cert.rules, {}).depends, cert.state) - {cert.state}
        return ([(rule.head, rule.body) for rule in cert.rules if rule.head.pred != cert.goal.pred],
                {p: cert.inputs.get(p) for p in cone})

    for k, cert in enumerate(chain.parts):
        result = check_certificate(cert)
        if not result.valid:
            return fail(k, result.message.removeprefix("invalid: "))
        if cert.state != first.state:
            return fail(k, f"its state predicate is {render_name(cert.state)}, not {render_name(first.state)}")
        if dynamics(cert) != dynamics(first):
            return fail(k, "its rules, or the input facts its states depend on, differ from the first segment's")
        if k > 0:
            starts = cert.inputs.get(cert.state, frozenset())
            if len(starts) != 1 or next(iter(starts)) not in results[-1].ends:
                return fail(k, f"it does not start in exactly one state where segment {k}'s goal first holds")
        results.append(result)
        lengths.append(len(cert.layers))
    total = sum(lengths)
    return CertificateResult(True, f"valid: segments: {len(lengths)} segments of {', '.join(map(str, lengths))} "
                                   f"moves ({total} in all), each shortest from where the previous one ended",
                             "segments", sum(r.facts for r in results), first.program_sha256)


class _World:
    """The goal's cone, its input facts, and the exact model of whatever must be exact, computed on demand."""

    def __init__(self, cert: Certificate):
        self.rules_by_head: dict[str, list] = {}
        for rule in cert.rules:
            self.rules_by_head.setdefault(rule.head.pred, []).append(rule)
        self.models = Models(cert.rules, cert.inputs)
        self.cone = self.cone_of(cert.goal.pred)
        for pred in sorted(self.cone):
            if pred not in cert.inputs:
                raise Reject(f"the certificate lacks the input facts of {render_name(pred)}, which the cone of "
                             f"{render_name(cert.goal.pred)} needs")
        self.inputs = cert.inputs
        self.join_steps = 0
        self.limit = evaluate.MAX_JOIN_STEPS + 100 * (sum(map(len, cert.model.values())) + sum(map(len, cert.layers)))

    def cone_of(self, pred: str) -> set:
        return _cone(self.models.depends, pred)

    def derived(self, pred: str) -> bool:
        return pred in self.rules_by_head

    def exact(self, pred: str) -> Relation:
        """The complete relation of `pred` in the perfect model: its input facts, or recomputed from its cone."""
        return self.models.relation(pred) if self.derived(pred) else Relation(self.inputs.get(pred, ()))

    def count(self, candidates: int) -> None:
        self.join_steps += candidates
        if self.join_steps > self.limit:
            raise Reject(f"joins examined more than {self.limit} tuples, the checker's limit for this certificate")

    def heads(self, rule, sources: list):
        """The head tuples of every instance of `rule` whose positive atom i reads `sources[i]`, negated atoms
        judged against the exact model."""
        try:
            plan = _Plan(rule)
        except Reject as err:
            raise Reject(f"unsafe rule: {err}") from None
        negated: dict[str, Relation] = {}

        def closed_world(pred):
            if pred not in negated:
                negated[pred] = self.exact(pred)
            return negated[pred]

        try:
            for subst in plan.solutions(sources, closed_world, self.count):
                yield tuple(value(arg, subst) for arg in rule.head.args)
        except Reject as err:
            raise Reject(f"rule {rule.id}: {err}") from None


def _closed(cert: Certificate, world: _World) -> None:
    derived = sorted(p for p in world.cone if world.derived(p))
    for pred in sorted(cert.model):
        if pred not in world.cone or not world.derived(pred):
            raise Reject(f"the model lists {render_name(pred)}, which is not a derived predicate of the cone of "
                         f"{render_name(cert.goal.pred)}")
    exact = set()
    for pred in derived:
        if pred not in cert.model:
            raise Reject(f"the model does not list {render_name(pred)}, a derived predicate of the cone")
        for rule in world.rules_by_head[pred]:
            for lit in rule.body:
                if isinstance(lit, Atom) and lit.negated and world.derived(lit.pred):
                    exact |= world.cone_of(lit.pred) | {lit.pred}
    listed = {p: Relation(cert.model[p]) if p in cert.model else Relation(cert.inputs[p]) for p in world.cone}
    for pred in derived:
        missing = cert.inputs[pred] - cert.model[pred]
        if missing:
            raise Reject(f"the model of {render_name(pred)} lacks its input fact {_fact(pred, min(missing, key=repr))}")
    for pred in sorted(exact & set(derived)):
        model = world.exact(pred).tuples
        if model != cert.model[pred]:
            extra, lacking = cert.model[pred] - model, model - cert.model[pred]
            which = (f"lists {_fact(pred, min(extra, key=repr))}, which is not in it" if extra else
                     f"lacks {_fact(pred, min(lacking, key=repr))}")
            raise Reject(f"{render_name(pred)} is negated in the cone, so its model must be exact, but the "
                         f"certificate {which}")
    for pred in derived:
        if pred in exact:
            continue
        for rule in world.rules_by_head[pred]:
            for head in world.heads(rule, [listed[atom.pred] for atom in _positives(rule)]):
                if head not in cert.model[pred]:
                    raise Reject(f"the model is not closed: rule {rule.id} derives {_fact(pred, head)} from "
                                 f"listed facts, and the model does not list it")
    witness = listed[cert.goal.pred].find(cert.goal.args, {})
    if witness is not None:
        raise Reject(f"the goal is listed: {_fact(cert.goal.pred, witness)}")


def _shortest(cert: Certificate, world: _World) -> set:
    """Checks a shortest certificate; returns the goal facts that first follow at depth L."""
    state, goal = cert.state, cert.goal.pred
    if state not in world.cone or not world.derived(state):
        raise Reject(f"the state predicate {render_name(state)} is not a derived predicate of the goal's cone")
    upper = {p for p in world.cone if state in world.cone_of(p)}
    if not upper <= {state, goal}:
        raise Reject(f"{render_name(min(upper - {state, goal}))} depends on the state predicate {render_name(state)}; "
                     f"only the goal may (a shortest certificate covers goal rules over states)")
    readers = [rule for p in sorted(upper) for rule in world.rules_by_head.get(p, ())]
    for rule in readers:
        states = [atom for atom in _positives(rule) if atom.pred == state]
        for lit in rule.body:
            if isinstance(lit, Atom) and lit.pred in upper and lit.negated:
                raise Reject(f"rule {rule.id} negates {render_name(lit.pred)}, which depends on the state predicate")
            if isinstance(lit, Atom) and lit.pred == goal != state:
                raise Reject(f"rule {rule.id} reads the goal predicate {render_name(goal)}; a shortest certificate "
                             f"needs goal rules over states, not recursion through the goal")
        if rule.head.pred == state and len(states) > 1:
            raise Reject(f"rule {rule.id} reads the state predicate twice; moves need one state per step")
    lower = {p: world.exact(p) for p in sorted(world.cone - upper)}
    base = [rule for rule in world.rules_by_head[state] if not any(a.pred == state for a in _positives(rule))]
    steps = [rule for rule in world.rules_by_head[state] if rule not in base]

    def derive(rules, layer: Relation) -> set:
        out = set()
        for rule in rules:
            out.update(world.heads(rule, [layer if atom.pred == state else lower[atom.pred]
                                          for atom in _positives(rule)]))
        return out

    seen: set = set()
    layer = Relation(set(cert.inputs[state]) | derive(base, Relation()))
    for depth, listed in enumerate(cert.layers):
        if listed != layer.tuples:
            extra, lacking = listed - layer.tuples, layer.tuples - listed
            which = (f"lists {_fact(state, min(extra, key=repr))}, which is not in it" if extra else
                     f"lacks {_fact(state, min(lacking, key=repr))}")
            raise Reject(f"layer {depth} is not the states first reached at depth {depth}: the certificate {which}")
        seen |= layer.tuples
        layer = Relation(derive(steps, layer) - seen)
    early = _follows(cert, world, Relation(seen), lower)
    if early:
        raise Reject(f"the goal follows already from layers 0..{len(cert.layers) - 1}: "
                     f"{_fact(goal, min(early, key=repr))}")
    ends = _follows(cert, world, Relation(seen | layer.tuples), lower)
    if not ends:
        raise Reject(f"the goal does not follow from layers 0..{len(cert.layers)} either (layer "
                     f"{len(cert.layers)} has {len(layer.tuples)} states)")
    return ends


def _follows(cert: Certificate, world: _World, states: Relation, lower: dict) -> set:
    """The facts matching the goal that follow from `states` (and the exact lower model)."""
    goal = cert.goal
    found = set(states.tuples) if goal.pred == cert.state else set(cert.inputs[goal.pred])
    for rule in world.rules_by_head.get(goal.pred, ()) if goal.pred != cert.state else ():
        found.update(world.heads(rule, [states if a.pred == cert.state else lower[a.pred]
                                        for a in _positives(rule)]))
    return {t for t in found if match(goal.args, t, {}) is not None}


def _cone(depends: dict, pred: str) -> set:
    """`pred` and every predicate it depends on, through positive or negated atoms, transitively."""
    cone, stack = {pred}, [pred]
    while stack:
        for dep in depends.get(stack.pop(), ()):
            if dep not in cone:
                cone.add(dep)
                stack.append(dep)
    return cone


def _positives(rule) -> list:
    return [lit for lit in rule.body if isinstance(lit, Atom) and not lit.negated]


def _fact(pred: str, args: tuple) -> str:
    return render_atom(pred, [render_const(arg) for arg in args])


__all__ = ["CertificateResult", "FORMAT", "VERSION", "check_certificate", "is_certificate", "read_certificate"]
