"""Facts from files (crl/program/inputs.py): `#input PRED "FILE"` and `--facts DIR`, in TSV, CSV and Parquet.

What is pinned: which fields are integers and which symbols, quoting in both formats, empty lines,
CRLF and a byte-order mark, every error at file:line:col with exit 2, and (a property) that rows
written as a TSV file, as a CSV file and as crl facts give one model.
"""

from __future__ import annotations

import csv
import io
import re
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import crl
from crl import cli
from crl.program import inputs
from crl.syntax.nodes import format_fact

RULES = "path(X, Y) :- edge(X, Y).\npath(X, Z) :- path(X, Y), edge(Y, Z).\n"


def program(tmp_path, files: dict[str, str | bytes], text: str = '#input edge "edge.tsv"\n' + RULES):
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content if isinstance(content, bytes) else content.encode("utf-8"))
    (tmp_path / "main.crl").write_text(text, encoding="utf-8")
    return crl.load(tmp_path / "main.crl")


def error(tmp_path, files, text='#input edge "edge.tsv"\n' + RULES) -> crl.CrlError:
    with pytest.raises(crl.CrlError) as info:
        program(tmp_path, files, text)
    return info.value


def test_integers_are_integers_and_every_other_field_is_a_symbol(tmp_path):
    tsv = 'a\t1\n-3\t007\n"12"\tNew York\n+5\t1_000\n-\t1-2\n"say \\"hi\\"\\tthere"\t""\n'
    facts = program(tmp_path, {"edge.tsv": tsv}).facts["edge"]
    assert facts == {("a", 1), (-3, 7), ("12", "New York"), ("+5", "1_000"), ("-", "1-2"),
                     ('say "hi"\tthere', "")}


def test_csv_quotes_as_rfc_4180_a_quoted_field_is_always_a_symbol(tmp_path):
    text = '#input edge "edge.csv"\n' + RULES
    rows = 'a,1\n"12",12\n"with\ttab, and comma","say ""hi"""\nplain\ttab,"-4"\n'
    facts = program(tmp_path, {"edge.csv": rows}, text).facts["edge"]
    assert facts == {("a", 1), ("12", 12), ("with\ttab, and comma", 'say "hi"'), ("plain\ttab", "-4")}


def test_empty_lines_crlf_and_a_byte_order_mark_are_not_data(tmp_path):
    data = "\ufeffa\tb\r\n\r\n\nb\tc\r\n\n".encode("utf-8")
    model = crl.evaluate(program(tmp_path, {"edge.tsv": data}))
    assert model.facts("path") == {("a", "b"), ("b", "c"), ("a", "c")}


def test_paths_are_relative_to_the_file_with_the_directive_and_may_go_up(tmp_path):
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "edge.tsv").write_text("1\t2\n", encoding="utf-8")
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "lib.crl").write_text('#input edge "../data/edge.tsv"\n', encoding="utf-8")
    (tmp_path / "main.crl").write_text('#include "src/lib.crl"\n' + RULES, encoding="utf-8")
    assert crl.evaluate(crl.load(tmp_path / "main.crl")).facts("path") == {(1, 2)}
    (tmp_path / "data" / "edge.tsv").write_text("1\t2\t3\n", encoding="utf-8")
    with pytest.raises(crl.CrlError) as info:
        crl.load(tmp_path / "main.crl")
    assert str(info.value).startswith("../data/edge.tsv:1:5: error[arity_mismatch]")  # named as written


@pytest.mark.parametrize("name,content,where", [
    ("edge.tsv", "a\tb\nb\tc\nc\td\te\n", "edge.tsv:3:5: error[arity_mismatch]: this line has 3 fields, but edge "
                                          "has arity 2"),
    ("edge.tsv", "a\tb\n\nonly\n", "edge.tsv:3:5: error[arity_mismatch]: this line has 1 field"),
    ("edge.tsv", 'a\tb\nc\t"open\n', "edge.tsv:2:3: error[bad_value]: a field that starts with '\"'"),
    ("edge.tsv", "a\t" + "9" * 4301 + "\n", "edge.tsv:1:3: error[bad_value]: the value is an integer of more "
                                            "than 4300 digits"),
    ("edge.tsv", "a\tb\n" + "x" * 10_001 + "\tb\n", "edge.tsv:2:1: error[bad_value]: a field of 10,001 characters"),
    ("edge.csv", 'a,b\nc,"d"x\n', "edge.csv:2:3: error[input_error]: a quote inside a field"),
    ("edge.csv", 'a,b\n"c",d,e\n', "edge.csv:2:1: error[arity_mismatch]: this line has 3 fields"),
    ("edge.tsv", b"a\tb\nc\t\xff\n", "edge.tsv:2:3: error[input_error]: edge.tsv is not UTF-8 text (byte 6)"),
])
def test_a_bad_line_is_reported_at_its_file_line_and_column(tmp_path, name, content, where):
    exc = error(tmp_path, {name: content}, f'#input edge "{name}"\n' + RULES)
    assert str(exc).startswith(where)
    assert exc.exit_code == 2


def test_the_arity_the_program_gives_is_noted(tmp_path):
    exc = error(tmp_path, {"edge.tsv": "a\tb\tc\n"})
    assert "edge.tsv:1:5: error[arity_mismatch]: this line has 3 fields, but edge has arity 2" in str(exc)
    assert "main.crl:2:15: note: edge has 2 arguments here" in str(exc)


@pytest.mark.parametrize("setup,message", [
    (lambda d: None, "main.crl:1:1: error[input_error]: no such fact file: edge.tsv"),
    (lambda d: (d / "edge.tsv").mkdir(), "main.crl:1:1: error[input_error]: edge.tsv is a directory"),
    (lambda d: (d / "edge.txt").write_text("a\tb\n"), "main.crl:1:1: error[input_error]: cannot tell the format of "
                                                      "edge.txt"),
])
def test_a_file_that_is_not_there_or_not_a_fact_file_is_reported_at_the_directive(tmp_path, setup, message):
    setup(tmp_path)
    name = "edge.txt" if "txt" in message else "edge.tsv"
    exc = error(tmp_path, {}, f'#input edge "{name}"\n' + RULES)
    assert str(exc).startswith(str(tmp_path / message.split(":")[0]) + message[len("main.crl"):])


def test_a_file_too_large_is_refused_before_it_is_read(tmp_path, monkeypatch):
    monkeypatch.setattr(inputs, "MAX_FILE_BYTES", 10)
    exc = error(tmp_path, {"edge.tsv": "a\tb\nc\td\ne\tf\n"})
    assert "edge.tsv has 12 bytes, more than a fact file may (10)" in str(exc)
    assert exc.code == "input_error"


def test_the_facts_folder_reads_a_file_per_predicate_the_program_mentions(tmp_path):
    folder = tmp_path / "facts"
    folder.mkdir()
    (folder / "edge.tsv").write_text("a\tb\nb\tc\n", encoding="utf-8")
    (folder / "README.md").write_text("not facts\n", encoding="utf-8")
    (tmp_path / "main.crl").write_text(RULES + "edge(c, d).\n", encoding="utf-8")
    model = crl.evaluate(crl.load(tmp_path / "main.crl", facts=folder))
    assert ("a", "d") in model.facts("path") and len(model.facts("path")) == 6
    (folder / "edges.csv").write_text("a,b\n", encoding="utf-8")
    with pytest.raises(crl.CrlError, match="the program never mentions edges") as info:
        crl.load(tmp_path / "main.crl", facts=folder)
    assert info.value.code == "unknown_predicate"
    (folder / "edges.csv").rename(folder / "edge.csv")
    with pytest.raises(crl.CrlError, match="two fact files for edge"):
        crl.load(tmp_path / "main.crl", facts=folder)


def test_crl_run_facts_prints_the_answers_and_exits_2_on_a_bad_line(tmp_path, capsys):
    folder = tmp_path / "facts"
    folder.mkdir()
    (folder / "edge.tsv").write_text("a\tb\nb\tc\n", encoding="utf-8")
    (tmp_path / "main.crl").write_text(RULES + "?- path(a, X).\n", encoding="utf-8")
    assert cli.main(["run", str(tmp_path / "main.crl"), "--facts", str(folder)]) == 0
    assert "X = b\nX = c\n(2 answers)" in capsys.readouterr().out
    assert cli.main(["prove", "path(a, c)", str(tmp_path / "main.crl"), "--facts", str(folder)]) == 0
    assert "2 axioms" in capsys.readouterr().out
    (folder / "edge.tsv").write_text("a\tb\nb\n", encoding="utf-8")
    assert cli.main(["run", str(tmp_path / "main.crl"), "--facts", str(folder)]) == 2
    assert capsys.readouterr().err.startswith(f"{folder / 'edge.tsv'}:2:2: error[arity_mismatch]")
    assert cli.main(["run", str(tmp_path / "main.crl"), "--facts", str(tmp_path / "none")]) == 2
    assert "no such folder" in capsys.readouterr().err


def test_parquet_columns_are_typed(tmp_path):
    pa = pytest.importorskip("pyarrow")
    pq = pytest.importorskip("pyarrow.parquet")
    pq.write_table(pa.table({"src": ["a", "12", "c"], "dst": [1, 2, 3]}), tmp_path / "edge.parquet")
    text = '#input edge "edge.parquet"\n' + RULES
    assert program(tmp_path, {}, text).facts["edge"] == {("a", 1), ("12", 2), ("c", 3)}
    pq.write_table(pa.table({"src": ["a"], "dst": [1.5]}), tmp_path / "edge.parquet")
    assert "column 2 (dst) is of type double" in str(error(tmp_path, {}, text))
    pq.write_table(pa.table({"src": ["a"]}), tmp_path / "edge.parquet")
    assert error(tmp_path, {}, text).code == "arity_mismatch"


# Symbols of every awkward kind: ones that look like integers, quotes, tabs, newlines, commas, spaces, empty.
_symbols = st.one_of(st.sampled_from(["12", "-0", "007", "", '"', '"a"', "a\tb", "x\ny", "a,b", " ", "\ufeffz", "\r"]),
                     st.text(st.characters(blacklist_categories=("Cs",)), max_size=6))
_values = st.one_of(st.integers(-10**30, 10**30), _symbols)
_rows = st.lists(st.tuples(_values, _values), max_size=12)


def _tsv_field(value) -> str:
    """A value as the documented TSV field: an integer's digits; a symbol verbatim unless it could read as
    something else, then as a crl string."""
    if isinstance(value, int):
        return str(value)
    if value and not re.fullmatch("-?[0-9]+", value) and value[0] not in '"\ufeff' and not re.search("[\t\n\r]", value):
        return value
    return '"' + value.replace("\\", "\\\\").replace('"', '\\"').replace("\t", "\\t").replace("\n", "\\n") + '"'


@given(_rows)
def test_rows_as_tsv_as_csv_and_as_crl_facts_give_one_model(tmp_path_factory, rows):
    folder = tmp_path_factory.mktemp("rows")
    (folder / "edge.tsv").write_text("".join("\t".join(map(_tsv_field, row)) + "\n" for row in rows),
                                     encoding="utf-8")
    csv_rows = [row for row in rows if not any(isinstance(v, str) and ("\n" in v or "\r" in v) for v in row)]
    out = io.StringIO()
    csv.writer(out, quoting=csv.QUOTE_NONNUMERIC, lineterminator="\n").writerows(csv_rows)
    (folder / "edge.csv").write_text(out.getvalue(), encoding="utf-8")
    facts = "".join(format_fact("edge", row) + ".\n" for row in rows)
    expected = crl.evaluate(crl.parse(RULES + facts)).facts("path")
    from_tsv = crl.evaluate(crl.parse('#input edge "edge.tsv"\n' + RULES, str(folder / "main.crl")))
    assert from_tsv.facts("edge") == set(rows)
    assert from_tsv.facts("path") == expected
    from_csv = crl.evaluate(crl.parse('#input edge "edge.csv"\n' + RULES, str(folder / "main.crl")))
    assert from_csv.facts("edge") == set(csv_rows)


def test_a_program_keeps_no_syntax_node_per_fact_and_rebuilds_from_what_it_keeps(tmp_path):
    from crl.program.program import build
    from crl.syntax import nodes as n

    folder = tmp_path / "facts"
    folder.mkdir()
    (folder / "edge.tsv").write_text("c\td\n", encoding="utf-8")
    (tmp_path / "main.crl").write_text(RULES + "edge(a, b). edge(b, c).\nstart(a).\n", encoding="utf-8")
    loaded = crl.load(tmp_path / "main.crl", facts=folder)
    assert not [item for item in loaded.items if isinstance(item, n.Rule) and not item.body]
    rebuilt = build(list(loaded.items))
    assert rebuilt.facts == loaded.facts == {"edge": {("a", "b"), ("b", "c"), ("c", "d")}, "start": {("a",)}}
    assert rebuilt.arities["start"][1] == loaded.arities["start"][1]  # the first fact's span, for errors
    with pytest.raises(crl.CrlError, match="start is used with 2 arguments"):
        build(list(loaded.items) + list(crl.syntax.parse_text("p(X) :- start(X, X).").items))


@pytest.mark.parametrize("pred", ["wall", "reached"])
def test_a_world_takes_no_input_file_of_what_its_map_defines_or_its_dynamics_derive(tmp_path, pred):
    (tmp_path / f"{pred}.tsv").write_text("1\t1\n", encoding="utf-8")
    exc = error(tmp_path, {}, f'grid {{\n#####\n#S.G#\n#####\n}}\n#input {pred} "{pred}.tsv"\n')
    assert exc.code == "world_error" and f"an #input of {pred}" in exc.message
    assert str(exc).startswith(f"{tmp_path / 'main.crl'}:6:1:")


# The fast reader (a file of integers only, parsed as one JSON array) against the careful one (field by
# field), and both against a reference written here: same facts, or the same error at the same line.
_odd = st.sampled_from(["-0", "007", "-007", "00", "+5", " 5", "5 ", "1-2", "-", "--1", "", '"12"', '"-3"', "1_0",
                        "1e3", "1.5", "a", "\u0661", "9" * 4300, "-" + "9" * 4300, "9" * 4301, "\r"])
# Mostly plain integers, so that a file is often all integers but one odd field.
_int_like = st.integers(0, 15).flatmap(lambda k: _odd if k == 0 else st.integers(-10**25, 10**25).map(str))
_PLAIN_INT = re.compile(r"-?(0|[1-9][0-9]*)")


def _reference(lines: list[list[str]]) -> set[tuple]:
    """Plain integers (no leading zero) as ints; only called on files of those."""
    return {tuple(int(field) for field in line) for line in lines}


def _outcome(read):
    try:
        return "rows", read()
    except crl.CrlError as exc:
        return "error", str(exc)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 5), st.lists(st.tuples(st.lists(_int_like, min_size=1, max_size=4),
                                             st.integers(0, 9).map(bool)), min_size=1, max_size=8),
       st.sampled_from(["\t", ","]), st.sampled_from(["\n", "\r\n"]), st.booleans(), st.booleans(), st.booleans(),
       st.sampled_from([1, 2, 3, 5, 8, 13, 40, inputs.CHUNK_BYTES]))
def test_the_fast_and_the_careful_reader_give_the_same_facts_or_the_same_error(
        tmp_path_factory, arity, drawn, sep, newline, final, bom, blank, chunk):
    # Most lines get the arity (padded or cut); a line drawn with False keeps its own number of fields.
    lines = [(fields * arity)[:arity] if keep else fields for fields, keep in drawn]
    text = newline.join(sep.join(line) for line in lines) + (newline if final else "")
    if blank:
        text = text.replace(newline, newline * 2, 1)
    data = (b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8")
    folder = tmp_path_factory.mktemp("fast")
    path = folder / ("edge.tsv" if sep == "\t" else "edge.csv")
    path.write_bytes(data)
    limit, default = sys.get_int_max_str_digits(), inputs.CHUNK_BYTES
    inputs.CHUNK_BYTES = chunk  # small blocks: an odd field, a CRLF, a long line at or across a block's border
    try:
        fast = inputs._all_integers(io.BytesIO(data), sep, arity)
        public = _outcome(lambda: inputs.read_facts(path, path.name, arity, pred="edge"))
    finally:
        inputs.CHUNK_BYTES = default
    assert sys.get_int_max_str_digits() == limit
    careful = _outcome(lambda: inputs._text(data.decode("utf-8").removeprefix("\ufeff"), path.name, arity, "edge",
                                            None, sep))
    assert public == careful  # facts, or the error with its file:line:col
    if fast is not None:
        assert careful == ("rows", fast)
    plain = all(len(line) == arity and all(_PLAIN_INT.fullmatch(f) and len(f.lstrip("-")) <= 4300 for f in line)
                for line in lines)
    if plain and not blank:  # the fast reader must take every file of plain integers, and be right
        assert fast == _reference(lines)


@pytest.mark.parametrize("content,where", [
    ("1\t2\n3\t4\n5\t" + "9" * 4301 + "\n", "edge.tsv:3:3: error[bad_value]: the value is an integer of more "
                                            "than 4300 digits"),
    ("1\t2\n3\t4\t5\n", "edge.tsv:2:5: error[arity_mismatch]: this line has 3 fields"),
    ("1\t2\n3\n", "edge.tsv:2:2: error[arity_mismatch]: this line has 1 field"),
])
def test_a_bad_line_in_a_file_of_integers_is_found_by_the_careful_reader(tmp_path, content, where):
    assert inputs._all_integers(io.BytesIO(content.encode()), "\t", 2) is None
    assert str(error(tmp_path, {"edge.tsv": content})).startswith(where)


def test_a_file_of_integers_read_in_small_blocks_gives_every_row_once(tmp_path, monkeypatch):
    # Blocks of 7 bytes: lines longer than a block, CRLF and a byte-order mark across borders; then one
    # field JSON refuses (007) in the last block, after rows of earlier blocks were made, and a symbol there.
    monkeypatch.setattr(inputs, "CHUNK_BYTES", 7)
    rows = {(i * 7919 % 100_003, -i) for i in range(300)}
    text = "".join(f"{a}\t{b}\r\n" for a, b in sorted(rows))
    assert program(tmp_path, {"edge.tsv": "\ufeff" + text}).facts["edge"] == rows
    assert program(tmp_path, {"edge.tsv": text + "007\t1"}).facts["edge"] == rows | {(7, 1)}
    exc = error(tmp_path, {"edge.tsv": text + "1\t2\t3\n"})
    assert str(exc).startswith("edge.tsv:301:5: error[arity_mismatch]: this line has 3 fields")
    assert program(tmp_path, {"edge.tsv": text + "a\t1"}).facts["edge"] == rows | {("a", 1)}
    assert program(tmp_path, {"edge.tsv": text + "\ufeff1\t2"}).facts["edge"] == rows | {("\ufeff1", 2)}


def test_integers_the_fast_reader_declines_keep_their_meaning(tmp_path):
    content = "1\t-2\n007\t-0\n-\t1-2\n"  # leading zeros and -0 are integers; - and 1-2 symbols
    assert inputs._all_integers(io.BytesIO(content.encode()), "\t", 2) is None
    assert program(tmp_path, {"edge.tsv": content}).facts["edge"] == {(1, -2), (7, 0), ("-", "1-2")}
    assert program(tmp_path, {"edge.tsv": "1\t-2\r\n0\t-0\r\n"}).facts["edge"] == {(1, -2), (0, 0)}


# Files with symbols: the column reader (each distinct field typed once, the column mapped at C speed)
# against a deliberately simple reader written here, line by line and field by field.
_field = st.one_of(st.integers(-10**20, 10**20).map(str), _odd, st.sampled_from(["a", "b", "New York", "x_1", "é"]),
                   st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\t\n\r\"\ufeff"),
                           max_size=4))


def _simple_tsv(text: str, arity: int):
    """What a TSV file means by the documented rules, without any of the reader's shortcuts: ("rows", rows);
    ("arity", the first line of another number of fields); or ("bad", the fields that are not values)."""
    lines = text.replace("\r\n", "\n").removesuffix("\r").split("\n")
    for number, line in enumerate(lines, 1):
        if line and len(line.split("\t")) != arity:
            return "arity", number
    rows, bad = set(), set()
    for line in filter(None, lines):
        row = []
        for field in line.split("\t"):
            if re.fullmatch("-?[0-9]+", field):
                if len(field.lstrip("-")) > 4300:
                    bad.add(field)
                row.append(int(field) if len(field.lstrip("-")) <= 4300 else None)
            elif field.startswith('"'):
                if not re.fullmatch(r'"(?:[^"\\\n]|\\.)*"', field):
                    bad.add(field)
                escapes = {"n": "\n", "t": "\t"}
                row.append(re.sub(r"\\(.)", lambda m: escapes.get(m.group(1), m.group(1)), field[1:-1]))
            else:
                row.append(field)
        rows.add(tuple(row))
    return ("bad", bad) if bad else ("rows", rows)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 3), st.lists(st.lists(_field, min_size=1, max_size=4), min_size=1, max_size=10),
       st.integers(0, 12), st.booleans())
def test_a_file_with_symbols_reads_as_a_simple_line_by_line_reader_says(tmp_path_factory, arity, drawn, odd, final):
    lines = [(fields * arity)[:arity] for fields in drawn]
    if odd < len(lines):  # now and then one line of another number of fields
        lines[odd] = lines[odd] + ["extra"] if odd % 2 else lines[odd][:-1]
    text = "\n".join("\t".join(line) for line in lines) + ("\n" if final else "")
    folder = tmp_path_factory.mktemp("symbols")
    (folder / "edge.tsv").write_text(text, encoding="utf-8")
    expected = _simple_tsv(text, arity)
    try:
        rows = inputs.read_facts(folder / "edge.tsv", "edge.tsv", arity, pred="edge")
    except crl.CrlError as exc:
        span = exc.span
        assert span.source.name == "edge.tsv"
        if expected[0] == "arity":
            assert exc.code == "arity_mismatch" and span.line == expected[1], (str(exc), expected)
        else:  # the field at the error's line and column is one the simple reader finds bad
            assert exc.code == "bad_value" and expected[0] == "bad", (str(exc), expected)
            line = text.replace("\r\n", "\n").split("\n")[span.line - 1]
            assert line[span.col - 1:].split("\t")[0] in expected[1], (str(exc), expected)
    else:
        assert expected[0] == "rows" and rows == expected[1], expected
        assert all(type(v) in (int, str) for row in rows for v in row)
        assert all(v is sys.intern(v) for row in rows for v in row if type(v) is str)  # one object per symbol


def test_a_file_s_rows_are_handed_to_the_engine_uncopied_and_stay_frozen(tmp_path):
    from crl.engine.evaluate import make_relations

    files = {"edge.tsv": "a\t1\nb\t2\n", "more.tsv": "c\t3\n"}
    loaded = program(tmp_path, files, '#input edge "edge.tsv"\n#input start "more.tsv"\n' + RULES)
    rows = loaded.facts["edge"]
    assert isinstance(rows, inputs.Rows) and rows == {("a", 1), ("b", 2)}
    relations = make_relations(loaded)
    assert relations["edge"].facts is rows  # edge is only read: the relation is the file's rows
    model = crl.evaluate(loaded)
    assert model.provenance("edge", ("a", 1)) is None and model.relation("edge").facts.get(("z", 0), 7) == 7
    with pytest.raises(KeyError):
        model.provenance("edge", ("z", 0))
    relations["edge"].insert(("c", 3), None)  # a write takes a dict of the relation's own first
    relations["edge"].discard(("a", 1))
    assert rows == {("a", 1), ("b", 2)} and set(relations["edge"].facts) == {("b", 2), ("c", 3)}
    loaded.add_facts("edge", [("d", 4)])  # so does the program
    assert rows == {("a", 1), ("b", 2)} and loaded.facts["edge"] == {("a", 1), ("b", 2), ("d", 4)}
    assert model.facts("path") == {("a", 1), ("b", 2)}
    twice = program(tmp_path, files, '#input edge "edge.tsv"\n#input edge "more.tsv"\n' + RULES)
    assert twice.facts["edge"] == {("a", 1), ("b", 2), ("c", 3)}
    derived = program(tmp_path, files, '#input path "edge.tsv"\n' + RULES + "path(c, d).\n")
    assert crl.evaluate(derived).facts("path") == {("a", 1), ("b", 2), ("c", "d")}


def test_a_blank_last_line_of_a_one_column_file_is_no_fact(tmp_path):
    text = '#input node "node.tsv"\nseen(X) :- node(X).\n'
    for content in ("0\na\n\n", "a\nb\n\n\n", "\na\n"):
        assert "" not in {v for (v,) in program(tmp_path, {"node.tsv": content}, text).facts["node"]}, content


# CSV: the reader (column by column, or line by line once a quote is in the file) against a deliberately
# simple RFC 4180 reader written here, character by character.
_csv_field = st.one_of(_field, _odd, st.sampled_from(['"12"', '"a,b"', '"say ""hi"""', '""', '"x', 'a"b', '"a"b',
                                                      '"\t"', '"-0"', '" 5"']))


def _simple_csv(text: str, arity: int):
    """("rows", rows), or what is wrong and the lines where the reader may report it: ("quote", lines) for a
    quote inside an unquoted field or a quoted field not closed, ("arity", lines) for a line of another number
    of fields, ("bad", lines) for an integer too long. A file with a quote is read line by line, so the first
    line wrong in any way is the one; a file without, the numbers of fields first, then the values, column by
    column (so any line with a bad field may be the one reported)."""
    lines = text.replace("\r\n", "\n").removesuffix("\r").split("\n")
    by_line = '"' in text
    long_int = re.compile(r"-?[0-9]{4301,}")
    parsed = []
    for number, line in enumerate(lines, 1):
        if not line:
            continue
        row, at = [], 0
        while True:
            if line[at:at + 1] == '"':
                value, at = "", at + 1
                while True:
                    close = line.find('"', at)
                    if close < 0:
                        return "quote", {number}
                    value += line[at:close]
                    if line[close + 1:close + 2] == '"':
                        value, at = value + '"', close + 2
                        continue
                    at = close + 1
                    break
                if at < len(line) and line[at] != ",":
                    return "quote", {number}
                row.append(("symbol", value))
            else:
                end = line.find(",", at)
                end = len(line) if end < 0 else end
                field = line[at:end]
                if '"' in field:
                    return "quote", {number}
                if by_line and long_int.fullmatch(field):
                    return "bad", {number}
                row.append(field if long_int.fullmatch(field) else
                           int(field) if re.fullmatch("-?[0-9]+", field) else ("symbol", field))
                at = end
            if at == len(line):
                break
            at += 1
        if by_line and len(row) != arity:
            return "arity", {number}
        parsed.append((number, row))
    wrong = [number for number, row in parsed if len(row) != arity]
    if wrong:
        return "arity", {wrong[0]}
    bad = {number for number, row in parsed for v in row if type(v) is str}
    if bad:
        return "bad", bad
    return "rows", {tuple(v[1] if type(v) is tuple else v for v in row) for _, row in parsed}


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 3), st.lists(st.lists(_csv_field, min_size=1, max_size=4), min_size=1, max_size=10),
       st.integers(0, 12), st.sampled_from(["\n", "\r\n"]), st.booleans(), st.booleans())
def test_a_csv_file_reads_as_a_simple_rfc_4180_reader_says(tmp_path_factory, arity, drawn, odd, newline, final, blank):
    lines = [(fields * arity)[:arity] for fields in drawn]
    if odd < len(lines):
        lines[odd] = lines[odd] + ["extra"] if odd % 2 else lines[odd][:-1]
    text = newline.join(",".join(line) for line in lines) + (newline if final else "")
    if blank:
        text = text.replace(newline, newline * 2, 1)
    folder = tmp_path_factory.mktemp("csv")
    (folder / "edge.csv").write_bytes(text.encode("utf-8"))
    expected = _simple_csv(text, arity)
    try:
        rows = inputs.read_facts(folder / "edge.csv", "edge.csv", arity, pred="edge")
    except crl.CrlError as exc:
        kind = {"arity_mismatch": "arity", "bad_value": "bad"}.get(exc.code, "quote")
        assert exc.span.source.name == "edge.csv", str(exc)
        assert kind == expected[0] and exc.span.line in expected[1], (str(exc), expected)
    else:
        assert expected == ("rows", rows)
        assert all(type(v) in (int, str) for row in rows for v in row)


@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="needs named pipes")
def test_a_fact_file_that_is_a_pipe_is_read_once(tmp_path):
    import os
    import threading

    fifo = tmp_path / "edge.tsv"
    os.mkfifo(fifo)
    writer = threading.Thread(target=fifo.write_text, args=("1\t2\n2\t3\n",))
    writer.start()
    try:
        rows = inputs.read_facts(fifo, "edge.tsv", 2, pred="edge")
    finally:
        writer.join(timeout=10)
    assert sorted(rows) == [(1, 2), (2, 3)]


@pytest.mark.parametrize("changed", [b"1.5\t2\n", b"1\tnull\n", b'1\t"2"\n', b"1e3\t2\n"])
def test_a_block_changed_since_the_first_pass_goes_to_the_careful_reader(changed):
    # The integer reader's second pass reads each block again; a file changed in between must not
    # let JSON make floats, nulls or strings into rows.
    with pytest.raises(inputs._NotPlain):
        list(inputs._block_rows(changed, 1, "\t", 2))


@pytest.mark.parametrize("field", ["0", "00", "01", "-0", "-00", "-01", "010", "-010", "08", "1", "-1", "10", "100"])
@pytest.mark.parametrize("where", ["first", "later"])
def test_a_field_with_a_leading_zero_reads_as_the_careful_reader_reads_it(tmp_path, field, where):
    # Whatever the integer reader converts with (JSON refuses a leading zero; C's strtol would read
    # 00, 01 and -0 as booleans in a pickle, 010 as octal), a file with such a field means what int() says.
    line = f"{field}\t7\n" if where == "first" else f"7\t{field}\n"
    content = "5\t6\n" * (where == "later") + line + "8\t9\n"
    rows = program(tmp_path, {"edge.tsv": content}).facts["edge"]
    expected = {tuple(int(f) for f in text.split("\t")) for text in content.splitlines()}
    assert rows == expected and all(type(v) is int for row in rows for v in row)
