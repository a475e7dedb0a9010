"""The fact shortcut of crl/syntax/parse.py against lark alone: the same tree, or the same error.

`_split_facts` lifts plain fact lines out of the text before lark sees it. The property test
draws texts from facts, rules spread over lines, comments, strings holding `.` and `%`, grid
blocks whose rows look like facts, include and legend lines and stray punctuation, and parses
each with the shortcut and with it switched off: every node, span and rule text must agree
(the shortcut leaves a fact's constant arguments without a span; nothing reports at one), or
both must fail with the same error at the same place.
"""

from __future__ import annotations

import dataclasses
from unittest import mock

from hypothesis import given, note, settings
from hypothesis import strategies as st

from crl.errors import CrlError, Span
from crl.syntax import nodes as n
from crl.syntax import parse

FACTS = ["p(1).", "edge(a, b).", "  k(1).  ", "q(-3, x_1).", "r().", "s( a , 2 ).", "t(1). % c", "t(1). // c",
         "not(1).", "p(mod).", 'u("a.b").', "v(1)", "w(1).\r", "grid(1).", "legend(1).", "k(007).", "k(- 1).",
         "k(1). k(2).", "k(1) .", "\tk(1)."]
RULES = ["p(X) :- q(X).", "p(X) :-\n  q(X),\n  k(1).", "p(X) :- q(X)\n.", "?- k(X).", "p(X) :- q(X), X != a.\nk(2).",
         "p(X) :- k(X),\nk(1)."]
COMMENTS = ["% k(1).", "// k(1).", "/* k(1).\nk(2).\n */", "/* */ k(1).", '% "', "/* % */", "% /*", "/*\n%*/k(3)."]
STRINGS = ['s("%").', 's("50% off.").', 's("a\\".").', 's("k(1).").', 's("/*").', 's("x",\n1).', 's("\\\\").']
GRIDS = ["grid {\n#.\nk(1).\n}", "grid { k(1). }", "grid {\nS.G.\n}", 'grid {\n% "\nk(1).\n}', "grid{\n/*\n}",
         "grid {\n#.#.\nk(1).\n#..G\n}\nk(2)."]
OTHERS = ['#include "x.crl"', 'legend "." wall.', 'legend "%" mud.', "(", ")", ".", ":-", '"', "/*", "%", "grid", "{",
          "}", "\r", "k", "1grid {\nk(1).\n}", "xgrid {\nk(1).\n}"]
PIECES = FACTS + RULES + COMMENTS + STRINGS + GRIDS + OTHERS
TEXTS = st.lists(st.tuples(st.sampled_from(PIECES), st.sampled_from(["\n", "\n", " ", "\n\n", ""])), max_size=12).map(
    lambda parts: "".join(piece + sep for piece, sep in parts))


def shape(node, in_fact: bool = False):
    """Everything a node holds, spans and texts included, as plain tuples."""
    if isinstance(node, Span):
        return (node.source.name, node.line, node.col, node.end_line, node.end_col)
    if isinstance(node, tuple):
        return tuple(shape(item, in_fact) for item in node)
    if not dataclasses.is_dataclass(node):
        return node
    fact = in_fact or (isinstance(node, n.Rule) and not node.body)
    fields = []
    for f in dataclasses.fields(node):
        if f.name == "span" and isinstance(node, n.Const) and fact:
            continue
        fields.append((f.name, shape(getattr(node, f.name), fact)))
    return (type(node).__name__, tuple(fields))


def outcome(text: str):
    try:
        module = parse.parse_text(text, "t.crl")
    except CrlError as exc:
        return ("error", exc.code, str(exc))
    return ("module", module.source_name, shape(module.items))


def without_shortcut(text: str):
    with mock.patch.object(parse, "_split_facts", lambda text, src: (text, [])):
        return outcome(text)


@settings(max_examples=400)
@given(TEXTS)
def test_the_shortcut_reads_every_text_as_lark_does(text):
    note(repr(text))
    assert outcome(text) == without_shortcut(text)


def test_a_fact_shaped_map_row_stays_in_the_map():
    # The row `k(1).` follows a row ending in '.', which once made it look like a statement.
    text = "grid {\n#..#.\nk(1).\n}\n"
    (block,) = parse.parse_text(text).items
    assert isinstance(block, n.GridBlock) and block.text == "#..#.\nk(1).\n"


def test_the_shortcut_takes_facts_after_comments_and_strings():
    # The shortcut still serves lines after a block comment, a legend or a comment holding '"'.
    text = '/* note */\na(1).\nlegend "." wall.\nb(2).\n% say "hi"\nc(3).\n'
    lifted = parse._split_facts(text, parse.Source("t.crl", text))[1]
    assert [str(rule) for rule in lifted] == ["a(1).", "b(2).", "c(3)."]
