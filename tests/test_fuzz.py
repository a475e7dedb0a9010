"""A small seeded run of benchmarks/fuzz.py: mutants of shipped programs, worlds and proofs through the CLI."""

from __future__ import annotations

import json
import random
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))
import fuzz  # noqa: E402


FILES = [ROOT / "examples" / "graph.crl", ROOT / "worlds" / "paper.crl", ROOT / "worlds" / "lava.crl"]


def test_a_seeded_fuzz_run_finds_nothing(tmp_path):
    # In this process (`crl.cli.main`, judged as a child's output would be): ~70 fresh processes would spend most
    # of their time importing crl. The run below keeps a few real `python -m crl.cli` processes.
    fuzzer = fuzz.Fuzzer(FILES, tmp_path, timeout=20.0, rng=random.Random(0), in_process=True)
    fuzzer.run(40)
    assert fuzzer.findings == [], fuzz.report(fuzzer, None, 0.0)
    # The run exercised what it claims to: every seed proof, mutants that crl refuses and some it accepts.
    assert len(fuzzer.proofs) == len(FILES)
    assert fuzzer.stats.exits.get(0) and fuzzer.stats.exits.get(2)


def test_a_few_mutants_in_fresh_processes_find_nothing(tmp_path):
    """Real `crl` processes: their exit codes and what they print at exit, which an in-process run cannot show."""
    fuzzer = fuzz.Fuzzer([ROOT / "worlds" / "paper.crl"], tmp_path, timeout=20.0, rng=random.Random(1))
    fuzzer.run(3)
    assert fuzzer.findings == [], fuzz.report(fuzzer, None, 0.0)
    assert len(fuzzer.proofs) == 1 and fuzzer.stats.proofs_written and fuzzer.stats.exits.get(0) and \
        fuzzer.stats.exits.get(2)


def test_in_process_runs_are_judged_as_processes_are(tmp_path, monkeypatch):
    """An exception out of `main` is a traceback, an argparse error its exit code, a run past its timeout a hang."""
    import crl.cli

    fuzzer = fuzz.Fuzzer([], tmp_path, timeout=0.5, rng=random.Random(0), in_process=True)
    code, output, _ = fuzzer.crl(["run", "--no-such-option"], {})
    assert code == 2 and "error: the following arguments are required" in output and fuzzer.findings == []

    def raises(argv):
        raise ValueError("a bug")

    def hangs(argv):
        time.sleep(5)

    for main in (raises, lambda argv: 3, hangs):
        monkeypatch.setattr(crl.cli, "main", main)
        assert fuzzer.crl(["run", "x.crl"], {}) is None
    assert [f.kind for f in fuzzer.findings] == ["traceback", "exit code", "hang"]
    assert "ValueError: a bug" in fuzzer.findings[0].detail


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
