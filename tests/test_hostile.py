"""A hostile program runs no code: user text never becomes Python source (crl/engine/compile.py).

Property tests feed symbols, predicate and variable names, `source=` names, file and directory
names and `#include` paths made of every ASCII control character, the Unicode line breaks
Python's tokenizer or `str.splitlines` honour, quotes, backslashes and `#`, with payloads that
print or write a file if they ever run. Each checks the model against the naive reference
(tests/reference.py), that nothing was printed (at the file-descriptor level), that the
working directory stays empty, and that every generated source is printable ASCII holding no
payload's text. The two injections found in review are replayed through
`crl run` in a subprocess (tests/hostile/ holds the first as a file).
"""

from __future__ import annotations

import contextlib
import os
import string
import subprocess
import sys
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st

import crl
import reference as ref
from crl.engine.maintain import Maintained

HOSTILE = Path(__file__).parent / "hostile"

# Characters that end a line for Python (\n, \r, \x0c ends nothing but is whitespace) or for
# str.splitlines (\x0b, \x0c, \x1c-\x1e, \x85, \u2028, \u2029), and every other ASCII control.
BREAKERS = [chr(c) for c in range(32)] + ["\x7f", "\x85", "\u2028", "\u2029"]
PAYLOADS = ["print('INJECTED')", "open('pwned', 'w')", "__import__('os').system('echo INJECTED')",
            "        ", "#", "\"", "'", "\\", "%", ".", "//", "/*", "*/", "{", "}", "\\n", "a"]
SYMBOL = st.lists(st.sampled_from(BREAKERS + PAYLOADS), min_size=1, max_size=8).map("".join)
# Names the grammar allows that are Python keywords, builtins or the generated code's own names.
PREDICATES = ["print", "exec", "def", "class", "lambda", "import", "None", "True", "_fault", "__import__",
              "run", "given", "out", "t", "h", "f0", "c0", "facts_0", "idx_1", "arith", "exc", "_c0", "_Rnew_2"]
VARIABLES = ["X", "_fault", "__import__", "_c0", "_Rfacts_0", "V_X", "None", "True", "_given0", "_part0", "Exc"]


def quoted(symbol: str) -> str:
    """A symbol as a crl string literal: only `\\`, `"` and newline need an escape."""
    return '"' + symbol.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


@st.composite
def hostile_programs(draw):
    """A program over hostile symbols, as (reference program, .crl text).

    Its rules cover each way a constant or name reaches the compiler: a fact column, a negated
    atom over an empty relation (dropped at compile time) and over a nonempty one, an index key,
    a membership test, a comparison, a head constant.
    """
    symbols = draw(st.lists(SYMBOL, min_size=3, max_size=6, unique=True))
    q, r, u, p, s, m, k = draw(st.lists(st.sampled_from(PREDICATES), min_size=7, max_size=7, unique=True))
    x, y = draw(st.lists(st.sampled_from(VARIABLES), min_size=2, max_size=2, unique=True))
    a, b, c = symbols[:3]
    facts = [(q, (v,)) for v in symbols] + [(u, (a, b)), (u, (c, c))]
    X, Y = ref.Var(x), ref.Var(y)
    rules = [
        ref.Rule(ref.Atom(p, (X,)), (ref.Atom(q, (X,)), ref.Not(ref.Atom(r, (b,))))),
        ref.Rule(ref.Atom(s, (X, c)), (ref.Atom(q, (X,)), ref.Cmp("!=", X, a), ref.Not(ref.Atom(u, (X, ref.ANON))))),
        ref.Rule(ref.Atom(m, (Y,)), (ref.Atom(u, (a, Y)), ref.Atom(q, (c,)))),
        ref.Rule(ref.Atom(k, (X, Y)), (ref.Atom(s, (X, Y)), ref.Atom(u, (Y, Y)), ref.Atom(q, (X,)))),
    ]

    def term(t):
        return t.name if isinstance(t, ref.Var) else "_" if isinstance(t, ref.Anon) else quoted(t)

    def atom(at):
        return f"{at.pred}({', '.join(term(t) for t in at.args)})"

    def literal(lit):
        if isinstance(lit, ref.Not):
            return "not " + atom(lit.atom)
        if isinstance(lit, ref.Cmp):
            return f"{term(lit.left)} {lit.op} {term(lit.right)}"
        return atom(lit)

    lines = [atom(ref.Atom(pred, args)) + "." for pred, args in facts]
    lines += [f"{atom(rule.head)} :- {', '.join(literal(lit) for lit in rule.body)}." for rule in rules]
    return ref.Program(facts=tuple(facts), rules=tuple(rules)), "\n".join(lines) + "\n"


def assert_model(model, program: ref.Program) -> None:
    expected = ref.evaluate(program)
    got = model.relations()
    for pred in set(got) | set(expected):
        assert set(got.get(pred, ())) == expected.get(pred, set()), pred


@contextlib.contextmanager
def generated_code():
    """Every source the engine compiles inside the block, for `assert_clean`."""
    from crl.engine import compile as compile_module

    sources: list[str] = []
    original = compile_module._code

    def recording(source, filename):
        sources.append(source)
        return original(source, filename)

    with mock.patch.object(compile_module, "_code", recording):
        yield sources


def assert_clean(sources: list[str]) -> None:
    """Generated code is printable ASCII lines, and no payload's text is in it."""
    assert sources
    for source in sources:
        assert set(source) <= set(string.printable) - set("\r\x0b\x0c"), source
        assert "INJECTED" not in source and "pwned" not in source, source


def assert_quiet(capfd, cwd: Path) -> None:
    out, err = capfd.readouterr()
    assert (out, err) == ("", "")
    assert list(cwd.iterdir()) == []


def evaluate_every_way(program: crl.Program, reference: ref.Program) -> None:
    """With and without proofs, every derived fact's proof checked, and maintained through an update."""
    assert_model(crl.evaluate(program, proofs=False), reference)
    model = crl.evaluate(program)
    assert_model(model, reference)
    for pred in sorted(program.derived()):
        for row in sorted(model.facts(pred), key=repr)[:2]:
            proof = model.proof(f"{pred}({', '.join(quoted(v) for v in row)})")
            assert crl.check(proof.to_json(), program=program).valid
    # The probes of incremental maintenance are compiled too: remove and re-add one fact.
    maintained = Maintained(program)
    pred, row = reference.facts[0]
    maintained.update(remove={pred: {row}})
    assert_model(maintained.update(add={pred: {row}}), reference)


QUIET = settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=40, deadline=None)


@QUIET
@given(hostile_programs(), SYMBOL)
def test_hostile_symbols_and_source_names_run_no_code(capfd, monkeypatch, tmp_path_factory, pair, source):
    reference, text = pair
    note(repr(text))
    note(f"source={source!r}")
    cwd = tmp_path_factory.mktemp("cwd")
    monkeypatch.chdir(cwd)
    with generated_code() as sources:
        evaluate_every_way(crl.parse(text, source=source), reference)
    assert_quiet(capfd, cwd)
    assert_clean(sources)


def path_part(symbol: str) -> str:
    """A hostile symbol usable as one file-name component: no NUL or '/', not '.' or '..'."""
    part = symbol.replace("\x00", "").replace("/", "").encode("utf-8")[:100].decode("utf-8", "ignore")
    return part if part not in ("", ".", "..") else f"{part}x"


@QUIET
@given(hostile_programs(), SYMBOL, SYMBOL, SYMBOL)
def test_hostile_file_directory_and_include_names_run_no_code(capfd, monkeypatch, tmp_path_factory, pair, folder, name,
                                                              included):
    reference, text = pair
    folder, name, included = path_part(folder), path_part(name), path_part(included) + ".inc.crl"
    note(repr((folder, name, included)))
    root = tmp_path_factory.mktemp("files")
    (root / folder).mkdir()
    facts, rules = text.split(":-", 1)[0].rsplit("\n", 1)
    # The facts go into the included file, the rules stay in the including one.
    (root / folder / included).write_text(facts + "\n", encoding="utf-8")
    main = root / folder / (name + ".main.crl")
    main.write_text(f"#include {quoted(included)}\n{rules}:-{text.split(':-', 1)[1]}", encoding="utf-8")
    cwd = tmp_path_factory.mktemp("cwd")
    monkeypatch.chdir(cwd)
    with generated_code() as sources:
        evaluate_every_way(crl.load(main), reference)
    assert_quiet(capfd, cwd)
    assert_clean(sources)


def run_crl(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "crl.cli", *args], cwd=cwd, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])}, timeout=120)


def test_a_carriage_return_in_a_negated_string_runs_no_code(tmp_path):
    # The generated code once carried `not r("...")` in a comment, and Python ends a line at a bare CR.
    # The payload prints INJECTED only if it runs: its text says 'INJ' 'ECTED'.
    case = HOSTILE / "negated_string_with_cr.crl"
    assert b"\r" in case.read_bytes()
    for command in (["run", str(case)], ["show", "joins", "--code", str(case)], ["prove", "p(a)", str(case)]):
        done = run_crl(*command, cwd=tmp_path)
        assert "INJECTED" not in done.stdout + done.stderr, command
        assert done.returncode == 0, (command, done.stderr)
    assert "p(a)." in run_crl("run", str(case), cwd=tmp_path).stdout
    assert list(tmp_path.iterdir()) == []


def test_a_file_name_with_newlines_runs_no_code(tmp_path):
    # The file name was written into the generated code's header comment.
    name = 'x\nprint("INJ" "ECTED")\n#.crl'
    (tmp_path / name).write_text("q(a).\np(X) :- q(X).\n")
    done = run_crl("run", name, cwd=tmp_path)
    assert "INJECTED" not in done.stdout + done.stderr
    assert done.returncode == 0 and "p(a)." in done.stdout
    script = ("import crl; m = crl.evaluate(crl.parse('q(a). p(X) :- q(X).', source='x\\nprint(\"INJ\" \"ECTED\")\\n#'));"
              "print(m.facts('p'))")
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120,
                          env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[1])})
    assert done.stdout == "{('a',)}\n" and "INJECTED" not in done.stderr


def test_generated_code_that_does_not_compile_is_an_internal_error(tmp_path, capsys, monkeypatch):
    from crl import cli
    from crl.engine import compile as compile_module

    def broken(source, filename):
        raise SyntaxError("invalid syntax")

    monkeypatch.setattr(compile_module, "_code", broken)
    path = tmp_path / "p.crl"
    path.write_text("q(a).\np(X) :- q(X).\n")
    assert cli.main(["run", str(path)]) == 3
    err = capsys.readouterr().err
    assert f"{path}:2:1: error[internal_error]" in err and "please report" in err
    assert "too_complex" not in err and "Traceback" not in err


def test_any_unexpected_exception_while_compiling_is_an_internal_error(monkeypatch):
    from crl.engine import compile as compile_module

    def broken(source, filename):
        raise ValueError("source code string cannot contain null bytes")

    monkeypatch.setattr(compile_module, "_code", broken)
    with pytest.raises(crl.CrlError) as info:
        crl.evaluate(crl.parse("q(a). p(X) :- q(X).", source="t.crl"))
    assert info.value.code == "internal_error" and info.value.exit_code == 3
    assert str(info.value).startswith("t.crl:1:7: error[internal_error]")


def test_python_nesting_limits_stay_too_complex():
    with pytest.raises(crl.CrlError) as info:
        crl.evaluate(crl.parse("q(3). p(Z) :- q(Y), Z = " + " * ".join(["Y"] * 400) + "."))
    assert info.value.code == "too_complex" and info.value.exit_code == 2
