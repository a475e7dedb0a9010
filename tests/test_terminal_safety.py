"""What crl prints never carries a symbol's control characters raw: a symbol from a stranger's file
cannot move the terminal's cursor, clear the screen or reorder the text around it. Escapes read back."""

from __future__ import annotations

import re
import subprocess
import sys

from hypothesis import given
from hypothesis import strategies as st

import crl
from crl.checker.terms import render_const
from crl.errors import ParseError
from crl.syntax.nodes import format_value

# C0 and C1 controls, DEL, line/paragraph separators, bidirectional controls.
UNSAFE = re.compile("[\x00-\x1f\x7f-\x9f\u061c\u200e\u200f\u2028-\u202e\u2066-\u2069]")
SYMBOLS = st.text(st.characters(blacklist_categories=["Cs"]), max_size=12)


@given(SYMBOLS)
def test_a_printed_symbol_has_no_control_character_and_reads_back(value):
    text = format_value(value)
    assert not UNSAFE.search(text)
    assert crl.parse(f"p({text}).").facts["p"] == {(value,)}


@given(SYMBOLS)
def test_the_checker_renders_symbols_without_control_characters(value):
    assert not UNSAFE.search(render_const(value))


def test_crl_run_prints_an_escape_sequence_escaped(tmp_path):
    source = tmp_path / "screen.crl"
    source.write_text('p("clear\\u{1b}[2J\\r\\u{202e}txt"). q(X) :- p(X).\n')
    out = subprocess.run([sys.executable, "-m", "crl.cli", "run", str(source)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert '"clear\\u{1b}[2J\\r\\u{202e}txt"' in out.stdout and not UNSAFE.search(out.stdout.replace("\n", ""))


def test_a_bad_code_point_escape_is_an_error_at_the_string():
    for bad in ("\\u{zz}", "\\u{d800}", "\\u{110000}", "\\u{}", "\\u{1234567}", "\\u{12"):
        try:
            crl.parse(f'p(1).\np("x{bad}").')
        except ParseError as err:
            assert (err.span.line, err.span.col) == (2, 3) and err.code == "parse_error"
        else:
            raise AssertionError(f"{bad} was accepted")
