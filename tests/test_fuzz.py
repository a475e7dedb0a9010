"""A small seeded run of benchmarks/fuzz.py: mutants of shipped programs, worlds and proofs through the CLI."""

from __future__ import annotations

import json
import random
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
import fuzz  # noqa: E402


def test_a_seeded_fuzz_run_finds_nothing(tmp_path):
    files = [ROOT / "examples" / "graph.crl", ROOT / "worlds" / "paper.crl", ROOT / "worlds" / "lava.crl"]
    fuzzer = fuzz.Fuzzer(files, tmp_path, timeout=20.0, rng=random.Random(0))
    fuzzer.run(40)
    assert fuzzer.findings == [], fuzz.report(fuzzer, None, 0.0)
    # The run exercised what it claims to: every seed proof, mutants that crl refuses and some it accepts.
    assert len(fuzzer.proofs) == len(files)
    assert fuzzer.stats.exits.get(0) and fuzzer.stats.exits.get(2)


def test_the_judge_catches_what_it_must(tmp_path):
    """The fuzzer's own oracle: a traceback, a bad exit code and a written proof the checker rejects are findings."""
    fuzzer = fuzz.Fuzzer([], tmp_path, timeout=20.0, rng=random.Random(0))
    fuzz.CRL, saved = ["python3", "-c", "import sys; print('Traceback (most recent call last):'); sys.exit(3)"], fuzz.CRL
    try:
        assert fuzzer.crl(["run", "x.crl"], {}) is None
    finally:
        fuzz.CRL = saved
    assert [f.kind for f in fuzzer.findings] == ["exit code"]
    proof = tmp_path / "p.json"
    proof.write_text(json.dumps({"format": "crl-proof", "version": 1, "nodes": []}))
    fuzzer.written_proof_checks(proof, tmp_path / "p.crl", ["prove"], {})
    assert [f.kind for f in fuzzer.findings] == ["exit code", "proof rejected"]


def test_mutations_are_seeded_and_change_their_input():
    text = (ROOT / "examples" / "graph.crl").read_text()
    first = [fuzz.mutate_text(text, random.Random(s)) for s in range(20)]
    assert first == [fuzz.mutate_text(text, random.Random(s)) for s in range(20)]
    assert sum(m != text for m in first) >= 18
    proof = {"a": [1, 2, {"b": "c"}], "d": 4}
    mutants = [fuzz.mutate_proof(proof, random.Random(s)) for s in range(20)]
    assert proof == {"a": [1, 2, {"b": "c"}], "d": 4} and sum(m != proof for m in mutants) >= 18
    touched: list = []
    fuzz.mutate_proof(proof, random.Random(0), touched)
    assert touched and all(path and path[0] in proof for path in touched)


def test_a_proofs_goal_reads_back_as_crl_text():
    assert fuzz._atom({"pred": "p", "args": ["New York", -3, "a"]}) == 'p("New York", -3, "a")'
    assert fuzz._atom({"pred": "done", "args": []}) == "done"
