"""A UTF-8 byte-order mark at the start of a .crl file (crl/syntax/include.py) is skipped, not read as text."""

from __future__ import annotations

import pytest

import crl

BOM = "\ufeff"


def test_a_byte_order_mark_is_skipped_in_a_file_and_in_what_it_includes(tmp_path):
    (tmp_path / "facts.crl").write_text(BOM + "edge(a, b).\nedge(b, c).\n", encoding="utf-8")
    (tmp_path / "main.crl").write_text(BOM + '#include "facts.crl"\npath(X, Y) :- edge(X, Y).\n'
                                       "path(X, Z) :- path(X, Y), edge(Y, Z).\n", encoding="utf-8")
    model = crl.evaluate(crl.load(tmp_path / "main.crl"))
    assert model.facts("path") == {("a", "b"), ("b", "c"), ("a", "c")}


@pytest.mark.parametrize("text,where", [
    (BOM + "  p(X) :- q(Y).\nq(a).\n", ":1:5: error[unbound_variable]"),  # X is in column 5
    (BOM + "q(a) q(b).\n", ":1:6: error[parse_error]"),
])
def test_positions_after_a_byte_order_mark_do_not_count_it(tmp_path, text, where):
    path = tmp_path / "bom.crl"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(crl.CrlError) as info:
        crl.load(path)
    assert str(info.value).startswith(str(path) + where)
    assert BOM not in str(info.value)
