"""proof.json -> a Coq .v file that coqc accepts exactly when the derivation holds (docs/proof-format.md, "Coq").

Owns: `export_coq(data) -> str`. The encoding follows measurements of what scales in Coq 8.16:

- Constants are one Coq type, `value := VInt (z : Z) | VSym (n : N)`: integers as binary integers, symbols as
  their index in the file's symbol table (the names appear only in a string list, escaped, for people). Every Coq
  identifier is generated from an index (P3, R7, n12), so no user text can break out of an identifier.
- An input predicate is data: a balanced search tree of its argument tuples (`D3`), and `P3 a b` is defined as
  `mem [a; b] D3 = true`, so an axiom is proved by `eq_refl` and `not p(...)` over input by computation
  (`mem ... = false`, or `none_fits` for a pattern with `_`): proved, not assumed.
- A derived predicate is an `Inductive` with one constructor per rule (`R<rule id>`; its arguments are the rule's
  variables, then one premise per body literal in body order, then one per head expression); predicates that
  depend on each other share one `Inductive ... with ...` block. Input facts of a derived predicate enter by one
  more constructor (`I3`). A comparison is a premise `c<op> l r = true` over `option value` (None: an arithmetic
  error such as division by zero), closed by `eq_refl`; the arithmetic is crl's (truncating `/` and `mod`, shifts
  by 0..63).
- Each proof node is one `Definition n<i>`, in the file's order, so the proof DAG is shared and no term is deep.
- `not q(...)` over a derived predicate has no cheap Coq proof (it needs a verified evaluator): each such use is an
  `Axiom naf_<node>_<k>`, and `Print Assumptions goal` lists exactly those.

Predicates are told apart by name and arity, as in crl. Integers beyond crl's 4300-digit limit are not refused
here; the checker refuses them.
"""

from __future__ import annotations

import json

from crl.checker.schema import Atom, AxiomNode, Cmp, Op, Var, read
from crl.errors import CrlError


class ExportError(CrlError):
    """A proof that cannot be written in Coq as it stands (it would not check in crl either)."""

    code = "export_error"


PRELUDE = """\
Require Import ZArith NArith List Bool String.
Import ListNotations.
Open Scope Z_scope.

Inductive value : Type := VInt (z : Z) | VSym (n : N).

Definition value_compare (a b : value) : comparison :=
  match a, b with
  | VInt x, VInt y => Z.compare x y
  | VInt _, VSym _ => Lt
  | VSym _, VInt _ => Gt
  | VSym x, VSym y => N.compare x y
  end.

Fixpoint tuple_compare (a b : list value) : comparison :=
  match a, b with
  | [], [] => Eq
  | [], _ => Lt
  | _, [] => Gt
  | x :: xs, y :: ys => match value_compare x y with Eq => tuple_compare xs ys | c => c end
  end.

Inductive tree : Type := Leaf | Node (l : tree) (k : list value) (r : tree).

Fixpoint mem (k : list value) (t : tree) : bool :=
  match t with
  | Leaf => false
  | Node l k' r => match tuple_compare k k' with Eq => true | Lt => mem k l | Gt => mem k r end
  end.

Fixpoint fits (p : list (option value)) (k : list value) : bool :=
  match p, k with
  | [], [] => true
  | None :: ps, _ :: ks => fits ps ks
  | Some v :: ps, w :: ks => match value_compare v w with Eq => fits ps ks | _ => false end
  | _, _ => false
  end.

Fixpoint none_fits (p : list (option value)) (t : tree) : bool :=
  match t with
  | Leaf => true
  | Node l k r => negb (fits p k) && none_fits p l && none_fits p r
  end.

Definition lift (f : Z -> Z -> option Z) (a b : option value) : option value :=
  match a, b with
  | Some (VInt x), Some (VInt y) => option_map VInt (f x y)
  | _, _ => None
  end.
Definition shift_ok (n : Z) : bool := (0 <=? n) && (n <=? 63).
Definition vadd := lift (fun x y => Some (x + y)).
Definition vsub := lift (fun x y => Some (x - y)).
Definition vmul := lift (fun x y => Some (x * y)).
Definition vdiv := lift (fun x y => if y =? 0 then None else Some (Z.quot x y)).
Definition vmod := lift (fun x y => if y =? 0 then None else Some (Z.rem x y)).
Definition vband := lift (fun x y => Some (Z.land x y)).
Definition vbor := lift (fun x y => Some (Z.lor x y)).
Definition vbxor := lift (fun x y => Some (Z.lxor x y)).
Definition vbshl := lift (fun x n => if shift_ok n then Some (Z.shiftl x n) else None).
Definition vbshr := lift (fun x n => if shift_ok n then Some (Z.shiftr x n) else None).
Definition vneg (a : option value) : option value :=
  match a with Some (VInt x) => Some (VInt (- x)) | _ => None end.

Definition ceq (a b : option value) : bool :=
  match a, b with Some x, Some y => match value_compare x y with Eq => true | _ => false end | _, _ => false end.
Definition cne (a b : option value) : bool :=
  match a, b with Some x, Some y => match value_compare x y with Eq => false | _ => true end | _, _ => false end.
Definition cord (f : Z -> Z -> bool) (a b : option value) : bool :=
  match a, b with Some (VInt x), Some (VInt y) => f x y | _, _ => false end.
Definition clt := cord Z.ltb.
Definition cle := cord Z.leb.
Definition cgt := cord Z.gtb.
Definition cge := cord Z.geb.

(* The proofs of computed premises, typed in full so that coqc checks them by conversion, not unification. *)
Definition yes : true = true := eq_refl.
Definition no : false = false := eq_refl.
"""

_OPS = {"+": "vadd", "-": "vsub", "*": "vmul", "/": "vdiv", "mod": "vmod", "band": "vband", "bor": "vbor",
        "bxor": "vbxor", "bshl": "vbshl", "bshr": "vbshr"}
_CMPS = {"=": "ceq", "!=": "cne", "<": "clt", "<=": "cle", ">": "cgt", ">=": "cge"}


def export_coq(data) -> str:
    """The Coq text of a proof given as a dict or JSON text; raises ProofFormatError if it is malformed."""
    return _Export(read(data)).text()


def coq_string(text: str) -> str:
    """A Coq string literal showing `text` in printable ASCII: `"` doubled (Coq's only escape inside a string),
    other characters outside ASCII's printable range written as JSON escapes.

    >>> print(coq_string('say "hi" \u00e9 *)'))
    "say ""hi"" \\u00e9 *)"
    """
    return '"' + "".join('""' if c == '"' else c if " " <= c <= "~" else json.dumps(c)[1:-1] for c in text) + '"'


class _Export:
    def __init__(self, proof):
        self.proof = proof
        self.rules = proof.rules
        self.derived = {(rule.head.pred, len(rule.head.args)) for rule in self.rules}
        self.preds: dict[tuple, int] = {}
        symbols = set()
        facts = [proof.goal, *proof.axioms, *(node.fact for node in proof.nodes)]
        for fact in facts:
            self._pred(fact.pred, len(fact.args))
            symbols.update(a for a in fact.args if type(a) is str)
        for pred, rows in proof.extensions.items():
            for row in rows:
                self._pred(pred, len(row))
                symbols.update(a for a in row if type(a) is str)
        for rule in self.rules:
            for atom in (rule.head, *rule.body):
                if isinstance(atom, Atom):
                    self._pred(atom.pred, len(atom.args))
                symbols.update(_symbols(atom))
        self.symbols = {name: i for i, name in enumerate(sorted(symbols))}
        self.constants: dict[tuple, str] = {}

    def _pred(self, pred: str, arity: int) -> int:
        return self.preds.setdefault((pred, arity), len(self.preds))

    def text(self) -> str:
        if not self.proof.nodes:
            raise ExportError("the proof has no nodes, so it proves nothing", hint="run crl check on it")
        out = [f"(* Generated by crl from a proof of {len(self.proof.nodes)} nodes; check with coqc. *)", PRELUDE]
        names = "; ".join(f"{coq_string(name)}%string" for name in self.symbols)
        out.append(f"(* The symbols, VSym i being the i-th: *)\nDefinition symbols : list string := [{names}].\n")
        names = "; ".join(f"({coq_string(pred)}%string, {arity}%nat)" for pred, arity in self.preds)
        out.append(f"(* The predicates, P i being the i-th: *)\nDefinition predicates : list (string * nat) := "
                   f"[{names}].\n")
        data = []
        for key, index in self.preds.items():
            data.append(f"Definition D{index} : tree := {self._tree(self._data(key))}.")
            if key not in self.derived:
                params = " ".join(f"a{i}" for i in range(key[1]))
                binder = f" ({params} : value)" if params else ""
                data.append(f"Definition P{index}{binder} : Prop := mem {self._list(params.split())} D{index} = true.")
        data.append("")
        data += [self._inductive(block) for block in self._blocks()]
        axioms, definitions = [], []
        for node in self.proof.nodes:
            definitions.append(self._node(node, axioms))
        out += self._constant_definitions() + data + axioms + [""] + definitions
        # The goal's node; when no node has the goal's fact, the last one, whose type coqc then rejects.
        goal = next((node.id for node in reversed(self.proof.nodes) if node.fact == self.proof.goal),
                    len(self.proof.nodes) - 1)
        out.append(f"\nDefinition goal : {self._fact(self.proof.goal)} := n{goal}.\nPrint Assumptions goal.\n")
        return "\n".join(out)

    def _data(self, key: tuple) -> list:
        pred, arity = key
        if pred in self.proof.extensions:
            rows = {row for row in self.proof.extensions[pred] if len(row) == arity}
        else:
            rows = {fact.args for fact in self.proof.axioms if fact.pred == pred and len(fact.args) == arity}
        return sorted(rows, key=lambda row: [(0, v, 0) if type(v) is int else (1, 0, self.symbols[v]) for v in row])

    def _tree(self, rows: list) -> str:
        if not rows:
            return "Leaf"
        middle = len(rows) // 2
        return f"(Node {self._tree(rows[:middle])} {self._list([self._const(v) for v in rows[middle]])} " \
               f"{self._tree(rows[middle + 1:])})"

    def _blocks(self) -> list[list[tuple]]:
        """The derived predicates in mutually recursive groups, each after the groups it depends on."""
        depends: dict[tuple, set] = {key: set() for key in self.derived}
        for rule in self.rules:
            for lit in rule.body:
                if isinstance(lit, Atom) and (lit.pred, len(lit.args)) in self.derived:
                    depends[(rule.head.pred, len(rule.head.args))].add((lit.pred, len(lit.args)))
        return _components(sorted(self.derived, key=self.preds.__getitem__), depends)

    def _inductive(self, block: list[tuple]) -> str:
        parts = []
        for key in block:
            index = self.preds[key]
            arrows = "value -> " * key[1]
            lines = [f"P{index} : {arrows}Prop :="]
            params = [f"a{i}" for i in range(key[1])]
            binder = f"forall {' '.join(params)} : value, " if params else ""
            lines.append(f"  | I{index} : {binder}mem {self._list(params)} D{index} = true -> "
                         f"{self._apply(f'P{index}', params)}")
            for rule in self.rules:
                if (rule.head.pred, len(rule.head.args)) == key:
                    lines.append(f"  | R{rule.id} : {self._constructor(rule)}")
            parts.append("\n".join(lines))
        return "Inductive " + "\nwith ".join(parts) + ".\n"

    def _constructor(self, rule) -> str:
        names = _rule_variables(rule)
        var = {name: f"v{i}" for i, name in enumerate(names)}
        heads = [f"h{i}" for i, arg in enumerate(rule.head.args) if isinstance(arg, Op)]
        premises = []
        for lit in rule.body:
            if isinstance(lit, Cmp):
                premises.append(f"{_CMPS[lit.op]} {self._term(lit.left, var)} {self._term(lit.right, var)} = true")
            elif not lit.negated:
                premises.append(self._atom(lit, var))
            else:
                premises.append(self._negation(lit, var))
        args = []
        for i, arg in enumerate(rule.head.args):
            if isinstance(arg, Op):
                premises.append(f"Some h{i} = {self._term(arg, var)}")
                args.append(f"h{i}")
            else:
                args.append(self._arg(arg, var))
        binders = [var[name] for name in names] + heads
        head = self._apply(f"P{self.preds[(rule.head.pred, len(rule.head.args))]}", args)
        quantifier = f"forall {' '.join(binders)} : value, " if binders else ""
        return quantifier + "".join(f"{p} -> " for p in premises) + head

    def _negation(self, atom: Atom, var: dict) -> str:
        """The premise `not atom` under `var` (variable -> Coq text); its other variables are existential."""
        key = (atom.pred, len(atom.args))
        existential: dict[str, str] = {}
        args = []
        for arg in atom.args:
            if isinstance(arg, Var) and arg.name not in var:
                args.append(existential.setdefault(arg.name, f"e{len(existential)}"))
            else:
                args.append(self._arg(arg, var))
        if key in self.derived:
            inner = f"~ {self._apply(f'P{self.preds[key]}', args)}"
            return f"(forall {' '.join(existential.values())} : value, {inner})" if existential else f"({inner})"
        if not existential:
            return f"mem {self._list(args)} D{self.preds[key]} = false"
        if len(existential) < sum(isinstance(a, Var) and a.name in existential for a in atom.args):
            raise ExportError(f"a negated atom of {atom.pred} repeats an existential variable; the Coq export does "
                              f"not encode that pattern")
        pattern = ["None" if isinstance(a, Var) and a.name in existential else f"Some {text}"
                   for a, text in zip(atom.args, args)]
        return f"none_fits {self._list(pattern)} D{self.preds[key]} = true"

    def _node(self, node, axioms: list) -> str:
        """`Definition n<id> : fact := proof term`, the node exactly as the proof gives it: a wrong subst, a
        missing or extra premise or a false comparison makes a term coqc rejects."""
        fact = self._fact(node.fact)
        key = (node.fact.pred, len(node.fact.args))
        if isinstance(node, AxiomNode):
            if key in self.derived:
                term = " ".join([f"I{self.preds[key]}", *(self._const(a) for a in node.fact.args), "yes"])
                return f"Definition n{node.id} : {fact} := {term}."
            return f"Definition n{node.id} : {fact} := yes."
        if node.rule >= len(self.rules):
            raise ExportError(f"step {node.id} uses rule {node.rule}, which does not exist")
        rule = self.rules[node.rule]
        names = _rule_variables(rule)
        missing = [name for name in names if name not in node.subst]
        if missing:
            raise ExportError(f"step {node.id}: the subst does not bind {missing[0]}, a variable of rule {rule.id}")
        terms = [f"R{rule.id}"] + [self._const(node.subst[name]) for name in names]
        # A head expression's value is the node's fact at that position: `Some h = expr` then checks it.
        terms += [self._const(node.fact.args[i]) for i, arg in enumerate(rule.head.args)
                  if isinstance(arg, Op) and i < len(node.fact.args)]
        premises = list(node.premises)
        for k, lit in enumerate(rule.body):
            if isinstance(lit, Cmp):
                terms.append("yes")
            elif not lit.negated:
                if premises:
                    terms.append(f"n{premises.pop(0)}")
            elif (lit.pred, len(lit.args)) in self.derived:
                name = f"naf_{node.id}_{k}"
                axioms.append(f"Axiom {name} : {self._negation(lit, {n: self._const(node.subst[n]) for n in names})}.")
                terms.append(name)
            else:
                if lit.pred not in self.proof.extensions:  # the data would be only the axioms: not a closed world
                    raise ExportError(f"step {node.id} negates {lit.pred}, and the proof lacks its extension",
                                      hint="the proof does not check; run crl check on it")
                # `none_fits pattern D = true` when the atom has existential variables, else `mem tuple D = false`.
                terms.append("yes" if any(isinstance(a, Var) and a.name not in names for a in lit.args) else "no")
        terms += [f"(@eq_refl (option value) (Some {self._const(node.fact.args[i])}))"
                  for i, arg in enumerate(rule.head.args) if isinstance(arg, Op) and i < len(node.fact.args)]
        terms += [f"n{premise}" for premise in premises]
        return f"Definition n{node.id} : {fact} := {' '.join(terms)}."

    def _fact(self, fact) -> str:
        return self._apply(f"P{self.preds[(fact.pred, len(fact.args))]}", [self._const(a) for a in fact.args])

    def _atom(self, atom: Atom, var: dict) -> str:
        return self._apply(f"P{self.preds[(atom.pred, len(atom.args))]}", [self._arg(a, var) for a in atom.args])

    def _arg(self, arg, var: dict) -> str:
        return var[arg.name] if isinstance(arg, Var) else self._const(arg)

    def _term(self, term, var: dict) -> str:
        if isinstance(term, Op):
            args = " ".join(self._term(a, var) for a in term.args)
            return f"({'vneg' if term.op == 'neg' else _OPS[term.op]} {args})"
        return f"(Some {self._arg(term, var)})"

    def _const(self, const) -> str:
        """A constant's name, `c<i>`: short to parse, and defined once (`Definition c4 : value := VInt 297.`)."""
        key = (type(const) is int, const)
        name = self.constants.get(key)
        if name is None:
            name = self.constants[key] = f"c{len(self.constants)}"
        return name

    def _constant_definitions(self) -> list[str]:
        out = []
        for (integer, const), name in self.constants.items():
            literal = (f"VInt {const}" if const >= 0 else f"VInt ({const})") if integer else \
                f"VSym {self.symbols[const]}%N"
            out.append(f"Definition {name} : value := {literal}.")
        return out

    @staticmethod
    def _apply(name: str, args: list) -> str:
        return f"({name} {' '.join(args)})" if args else name

    @staticmethod
    def _list(items: list) -> str:
        return f"[{'; '.join(items)}]"


def _rule_variables(rule) -> list[str]:
    """The variables a step's subst binds (of the head, positive atoms, comparisons), in order of appearance."""
    seen: dict[str, None] = {}

    def visit(term):
        if isinstance(term, Var):
            seen.setdefault(term.name, None)
        elif isinstance(term, Op):
            for arg in term.args:
                visit(arg)

    for arg in rule.head.args:
        visit(arg)
    for lit in rule.body:
        if isinstance(lit, Cmp):
            visit(lit.left)
            visit(lit.right)
        elif not lit.negated:
            for arg in lit.args:
                visit(arg)
    return list(seen)


def _symbols(part) -> set:
    if type(part) is str:
        return {part}
    if isinstance(part, (Atom, Op)):
        return set().union(*(_symbols(a) for a in part.args))
    if isinstance(part, Cmp):
        return _symbols(part.left) | _symbols(part.right)
    return set()


def _components(order: list, depends: dict) -> list[list]:
    """Strongly connected components (Tarjan, iterative), each after every component it depends on."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []
    for root in order:
        if root in index:
            continue
        work = [(root, iter(sorted(depends[root], key=order.index)))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            for child in children:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(depends[child], key=order.index))))
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    out.append(sorted(component, key=order.index))
    return out
