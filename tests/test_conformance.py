"""The public Datalog conformance suite (the `datalog-conformance` package) run through crl.

Every non-defeasible case is one test: its rules become crl text, its facts go in through
`Program.add_facts`, and crl's model must hold exactly the expected tuples of each predicate
the case names (the suite's own runner compares them). A case that expects an error passes
when crl raises a `CrlError` whose code means the same thing (`_ERROR_CODES`).

Soufflé and Crepe write variables in lowercase and symbols in quotes; crl writes variables
capitalised and reads a lowercase word in an argument as a symbol. `crl_rule` rewrites the
one convention to the other. Cases where crl deliberately differs are in `_DIFFERENCES`,
marked strict xfail with the reason, so a change of behaviour shows.
"""

from __future__ import annotations

import functools
import re
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import datalog_conformance as conformance
import pytest
import yaml
from datalog_conformance import plugin
from datalog_conformance import schema

import crl

# The suite names errors after the tool it was harvested from; these are crl's codes for each.
_ERROR_CODES = {
    "arity_mismatch": "arity_mismatch",
    "cyclic_negation": "cyclic_negation",
    "unbound_variable": "unbound_variable",
    "safety_violations": "unbound_variable",
    "SafetyViolationError": "unbound_variable",
}

_DIFFERENCES = {
    "unsafe_negation_variable_only_in_negative_literal":
        "`ok(X) :- person(X), not banned(X, Y).` is rejected by the gunray reference; crl reads Y, which occurs in "
        "one negated atom and nowhere else, as 'for no Y' (Nemo's reading, which the suite's nemo_negation cases "
        "expect of the same shape), and warns (existential_variable) instead of refusing a program with a clear meaning",
}

_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|[A-Za-z_][A-Za-z0-9_]*|.', re.S)
_KEYWORDS = {"not"}


def _uses_lowercase_variables(case) -> bool:
    return case.source.split("/", 1)[0] in ("souffle", "crepe")


def crl_rule(text: str, lowercase_variables: bool) -> str:
    """One rule of the suite as crl text: ends with '.', and lowercase variables capitalised.

    A lowercase word is a variable in Soufflé and Crepe unless it names a predicate (a '('
    follows) or is `not`; quoted symbols stay as they are.

    >>> crl_rule('T (x1, x3) :- R(x1, "a", x2), not S(x2, X)', True)
    'T (X1, X3) :- R(X1, "a", X2), not S(X2, X).'
    """
    text = text.strip()
    if not text.endswith("."):
        text += "."
    if not lowercase_variables:
        return text
    tokens = _TOKEN.findall(text)
    is_term = [token[0].isalpha() and not "".join(tokens[i + 1:]).lstrip().startswith("(")
               for i, token in enumerate(tokens)]
    uppercase = {token for token, term in zip(tokens, is_term) if term and token[0].isupper()}
    out = []
    for token, term in zip(tokens, is_term):
        if term and token[0].islower() and token not in _KEYWORDS:
            renamed = token[0].upper() + token[1:]
            if renamed in uppercase:
                raise ValueError(f"renaming {token} to {renamed} would merge two variables in {text}")
            token = renamed
        out.append(token)
    return "".join(out)


class CrlEvaluator:
    """The suite's `DatalogEvaluator` protocol over crl: a program in, `{predicate: tuples}` out.

    `predicates`, when given, are the only ones returned: the suite's runner compares just the predicates a case
    expects, and turning every other predicate's tuples (a million in hmmer's model) into its form costs more
    than a tenth of such a case. The model of the last program evaluated is kept, keyed by the program's rules and
    facts: the cases of one file share their program and differ only in what they expect of it."""

    def __init__(self, lowercase_variables: bool, predicates: Iterable[str] | None = None):
        self.lowercase_variables = lowercase_variables
        self.predicates = None if predicates is None else tuple(predicates)

    def evaluate(self, program) -> dict[str, set[tuple]]:
        key = program_key(program, self.lowercase_variables)
        if _last_model[0] != key:
            _last_model[:] = [None, None]
            text = "\n".join(crl_rule(rule, self.lowercase_variables) for rule in program.rules)
            crl_program = crl.parse(text, source="conformance.crl")
            for pred, rows in program.facts.items():
                crl_program.add_facts(pred, rows)
            _last_model[:] = [key, (crl_program.predicates(), crl.evaluate(crl_program, proofs=False))]
        predicates, model = _last_model[1]
        wanted = predicates if self.predicates is None else [pred for pred in self.predicates if pred in predicates]
        return {pred: model.facts(pred) for pred in wanted}


_last_model: list = [None, None]


def program_key(program, lowercase_variables: bool) -> tuple:
    """What crl's model of a suite program depends on: its rules, its facts and how its variables are written."""
    return (lowercase_variables, tuple(program.rules), tuple((pred, tuple(rows)) for pred, rows in program.facts.items()))

# Collection reads only each file's case names (`_scan`); a file is parsed when a test of it runs, once per test
# process (`_program_cases`), so the parse of the large fact files (lubm and hmmer, 20 MB: ~27 s of CPU with
# libyaml and the suite's schema) is paid by the process that runs their cases, not by every process that
# collects this module. Every test checks the names the scan found in its file against the parsed file (`load`),
# so a scan that missed, added or misnamed a case fails; a file where the scan finds no case is parsed at
# collection. The cases of a file over `_GROUPED_BYTES` run in one test process (--dist loadgroup), which alone
# parses the file and evaluates its program.
_ROOT = conformance.get_tests_dir()
_GROUPED_BYTES = 1_000_000
_TOP_LINE = re.compile(r"^([A-Za-z_]\w*):(.*)$", re.M)
_ENTRY_LINE = re.compile(r"^(- |  )([A-Za-z_]\w*):(.*)$", re.M)


def _scan(text: str) -> list[str] | None:
    """The names of a file's program cases, read from its lines as PyYAML writes them; None when it finds none.

    A single-case file has `name:` and `program:` as top-level keys; a multi-case file a top-level `tests:` list
    whose entries start with `- ` in column 0 and have their other keys indented by two.
    """
    top = {match.group(1): match for match in _TOP_LINE.finditer(text)}
    if "tests" not in top:
        return [yaml.safe_load(top["name"].group(2))] if "name" in top and "program" in top else None
    start = top["tests"].end()
    end = min((match.start() for match in top.values() if match.start() > start), default=len(text))
    entries: list[dict[str, str]] = []
    for match in _ENTRY_LINE.finditer(text, start, end):
        if match.group(1) == "- ":
            entries.append({})
        if entries:
            entries[-1].setdefault(match.group(2), match.group(3))
    names = [yaml.safe_load(entry.get("name", "")) for entry in entries if "program" in entry]
    return names or None


def _parse_file(path: Path) -> list[schema.TestCase]:
    """A file's cases exactly as the suite's discovery (`plugin.discover_yaml_tests`) reads them, with libyaml's
    C loader where there is one (the suite's pure-Python loader takes minutes on the large fact files)."""
    raw = yaml.load(path.read_text(encoding="utf-8"), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    if raw is None:
        return []
    if isinstance(raw, dict) and "tests" in raw:
        return plugin._load_multi_case_file(raw, path)
    return [schema.TestCase.from_dict(raw)]


@functools.lru_cache(maxsize=1)
def _program_cases(path: Path) -> list[schema.TestCase]:
    return [case for case in _parse_file(path) if case.program is not None]


@dataclass(frozen=True)
class CaseRef:
    """A case as collected: its file, its position among the file's program cases, and its name."""

    path: Path
    index: int
    name: str


def load(ref: CaseRef) -> schema.TestCase:
    """The case `ref` names, parsed; fails when the file's cases are not the ones collection found in it."""
    cases = _program_cases(ref.path)
    assert [case.name for case in cases] == _NAMES[ref.path], (
        f"{ref.path}: collection read the case names {_NAMES[ref.path]}, the suite's parse gives "
        f"{[case.name for case in cases]}: mend _scan")
    return cases[ref.index]


_NAMES: dict[Path, list[str]] = {}


def _cases():
    for path in sorted(_ROOT.rglob("*.yaml")):
        relative = path.relative_to(_ROOT)
        if "defeasible" in relative.parts:
            continue
        names = _scan(path.read_text(encoding="utf-8"))
        if names is None:
            names = [case.name for case in _parse_file(path) if case.program is not None]
        _NAMES[path] = names
        group = [pytest.mark.xdist_group(f"conformance-{path.stem}")] if path.stat().st_size > _GROUPED_BYTES else []
        for index, name in enumerate(names):
            marks = [pytest.mark.xfail(reason=_DIFFERENCES[name], strict=True)] if name in _DIFFERENCES else []
            yield pytest.param(CaseRef(path, index, name), id=f"{relative.with_suffix('').as_posix()}::{name}",
                               marks=marks + group)


CASES = list(_cases())


def test_the_scan_reads_the_names_the_parse_gives():
    entry = {"description": "a: b", "source": "s", "tags": ["t"], "program": {"rules": ["p(X) :- q(X)"],
                                                                             "facts": {"q": [[1], ["name: x"]]}}}
    files = [
        {"source": "s", "tags": ["t"], "tests": [{"name": "a", **entry}, {**entry, "name": "b: c"},
                                                {"name": "theory_only", "theory": {}}, {"name": "d", **entry}],
         "verification": {"name": "v"}},
        {"name": "one", **entry},
        {"name": "no_program", "theory": {}},
        {"tests": [{"name": "t", "theory": {}}], "name": "top"},
    ]
    for raw in files:
        entries = raw["tests"] if "tests" in raw else [raw]
        names = [entry["name"] for entry in entries if "program" in entry]
        assert _scan(yaml.safe_dump(raw)) == (names or None), raw


def test_a_case_fails_when_its_file_holds_other_cases_than_collection_read(monkeypatch):
    ref = next(param.values[0] for param in CASES if param.values[0].path.name == "transitive.yaml")
    assert load(ref).name == ref.name
    monkeypatch.setitem(_NAMES, ref.path, [ref.name, "a_case_the_file_lacks"])
    with pytest.raises(AssertionError, match="a_case_the_file_lacks"):
        load(ref)


def test_the_suite_has_its_114_cases():
    assert len(CASES) == 114


@pytest.mark.parametrize("case", CASES)
def test_conformance(case):
    case = load(case)
    assert case.skip is None
    evaluator = CrlEvaluator(_uses_lowercase_variables(case), None if case.expect is None else case.expect)
    if case.expect_error is not None:
        with pytest.raises(crl.CrlError) as raised:
            evaluator.evaluate(case.program)
        assert raised.value.code == _ERROR_CODES[case.expect_error], raised.value
        return
    conformance.YamlTestRunner(evaluator).run_test_case(case)
