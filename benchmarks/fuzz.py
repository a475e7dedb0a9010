"""A two-process fuzzer for the `crl` command: this process mutates inputs, a fresh `crl` process runs each one.

Inputs are mutations of the shipped programs (examples/), worlds (worlds/) and proofs crl writes for them. Every run
is judged by what a user sees, never by crl's internals:
- it ends within the timeout (no hang), with exit code 0, 1 or 2 (3 is crl's "internal error");
- nothing it prints holds "Traceback" or "internal error";
- a proof crl writes (`prove -o`, `plan -o`) is one `crl check` accepts;
- a mutated proof that `crl check` calls valid is valid too against the untampered program
  (`crl check --program`), unless the mutation changed the proof's premises (its `axioms` or `extensions`, the
  input facts it claims: the checker alone must trust those, and `--program` is what ties them to a program);
- a mutated proof valid against the untampered program proves a goal that holds there (`crl run -q GOAL`):
  tampering never forges a proof.

Run from the repository root; it exits 1 when it finds anything, and keeps each finding's input in --out:

    python benchmarks/fuzz.py --iterations 500 --seed 1
    python benchmarks/fuzz.py --iterations 40 --seed 0 --files examples/graph.crl worlds/paper.crl

Standard library only; crl is imported by the child processes, never here. `Fuzzer(..., in_process=True)` (what
tests/test_fuzz.py uses for most of its runs) instead calls `crl.cli.main` in this process, judged the same way:
a fresh process costs more in imports than most runs take.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CRL = [sys.executable, "-m", "crl.cli"]

SNIPPETS = (
    ".", ",", "(", ")", ":-", "?-", "not ", "X", "_", "a", "1", "-", "0", '"', "'", "%", "/*", "\n", "}", "{", "#",
    "S", "G", "a", "A", "~", " = ", " != ", " < ", " + ", " * ", " / 0", " mod ", " bshl 64", "9" * 60,
    "p(X) :- q(X).", "q(X) :- not p(X).", "start(1, 1).", "at(1, 1, 0).", 'legend "~" lava.', 'legend "~" mud.',
    "blocked(X, Y) :- wall(X, Y).", "grid {\n#SG#\n}\n", '#include "nowhere.crl"\n', "\ufeff", "\t", "é",
    "n(K, Y) :- n(J, X), K = J + 1, Y = X * X, J < 40.\nn(0, 7).\n",
)
"""Text a mutation inserts: punctuation, names, operators, whole statements that stress the contract."""


@dataclass
class Finding:
    kind: str
    command: list[str]
    detail: str
    inputs: dict[str, str] = field(default_factory=dict)


@dataclass
class Stats:
    runs: int = 0
    exits: dict[int, int] = field(default_factory=dict)
    proofs_written: int = 0
    mutants_valid: int = 0
    premises_refused: int = 0


def mutate_text(text: str, rng: random.Random) -> str:
    """One to three random edits of a program's text: characters, snippets, lines, numbers."""
    for _ in range(rng.randint(1, 3)):
        lines = text.split("\n")
        choice = rng.randrange(8)
        at = rng.randint(0, len(text))
        if choice == 0 and text:
            end = min(len(text), at + rng.randint(1, 8))
            text = text[:at] + text[end:]
        elif choice in (1, 2):
            text = text[:at] + rng.choice(SNIPPETS) + text[at:]
        elif choice == 3 and len(lines) > 1:
            i = rng.randrange(len(lines))
            lines.insert(rng.randrange(len(lines)), lines[i])
            text = "\n".join(lines)
        elif choice == 4 and len(lines) > 1:
            del lines[rng.randrange(len(lines))]
            text = "\n".join(lines)
        elif choice == 5 and len(lines) > 1:
            i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
            lines[i], lines[j] = lines[j], lines[i]
            text = "\n".join(lines)
        elif choice == 6:
            numbers = list(re.finditer(r"\d+", text))
            if numbers:
                m = rng.choice(numbers)
                new = rng.choice(["0", "-1", "63", "64", str(10**rng.randint(2, 30)), "9" * rng.randint(1, 5000)])
                text = text[:m.start()] + new + text[m.end():]
        elif text:
            text = text[:at] + chr(rng.choice([0x20, 0x2E, 0x23, 0x7D, 0x41, 0x61, 0x28, 0x29])) + text[at + 1:]
    return text


def _paths(value, prefix=()):
    """Every place in a JSON value, as a path of keys and indexes."""
    yield prefix
    if isinstance(value, dict):
        for key, item in value.items():
            yield from _paths(item, prefix + (key,))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _paths(item, prefix + (i,))


def _get(value, path):
    for part in path:
        value = value[part]
    return value


def mutate_proof(data: dict, rng: random.Random, touched: list | None = None) -> dict:
    """One or two structural edits of a proof: a value replaced, a key dropped, an item dropped, doubled or swapped.
    The paths edited are appended to `touched`."""
    data = copy.deepcopy(data)
    for _ in range(rng.randint(1, 2)):
        paths = [p for p in _paths(data) if p]
        path = rng.choice(paths)
        if touched is not None:
            touched.append(path)
        parent, last = _get(data, path[:-1]), path[-1]
        old = parent[last]
        choice = rng.randrange(6)
        if choice == 0 and isinstance(parent, dict):
            del parent[last]
        elif choice == 1 and isinstance(parent, list):
            parent.insert(rng.randrange(len(parent) + 1), copy.deepcopy(old))
        elif choice == 2 and isinstance(parent, list) and len(parent) > 1:
            j = rng.randrange(len(parent))
            parent[last], parent[j] = parent[j], parent[last]
        elif choice == 3 and isinstance(parent, list):
            del parent[last]
        elif type(old) is int:
            parent[last] = old + rng.choice([-1, 1, 2, 10**rng.randint(1, 40)])
        elif isinstance(old, str):
            parent[last] = rng.choice([old + "x", old.upper(), "", "a", "1", old[::-1]])
        else:
            parent[last] = rng.choice([0, -1, "a", None, True, [], {}])
    return data


def _atom(fact: dict) -> str:
    """A proof's fact as crl text: symbols double-quoted, so any symbol reads back as itself."""
    args = ", ".join(str(a) if type(a) is int else json.dumps(a) for a in fact["args"])
    return f"{fact['pred']}({args})" if fact["args"] else fact["pred"]


class Fuzzer:
    def __init__(self, files: list[Path], work: Path, timeout: float, rng: random.Random, in_process: bool = False):
        self.files = files
        self.in_process = in_process
        self.work = work
        self.timeout = timeout
        self.rng = rng
        self.stats = Stats()
        self.findings: list[Finding] = []
        self.proofs: list[tuple[Path, dict]] = []  # (the untampered program, a proof crl wrote for it)

    def crl(self, args: list[str], inputs: dict[str, str]) -> tuple[int, str, str] | None:
        """Run `crl ARGS` in a fresh process and judge its exit code and output: (exit code, everything it
        printed, its stdout), or None if the run was a finding."""
        command = CRL + args
        self.stats.runs += 1
        try:
            # In process only on the main thread, where SIGALRM can stop a hang; elsewhere a fresh process.
            here = self.in_process and threading.current_thread() is threading.main_thread()
            done = _in_process(args, self.work, self.timeout) if here else \
                subprocess.run(command, cwd=self.work, capture_output=True, timeout=self.timeout)
        except subprocess.TimeoutExpired:
            self.findings.append(Finding("hang", args, f"no answer within {self.timeout} s", inputs))
            return None
        output = (done.stdout + done.stderr).decode("utf-8", "replace")
        self.stats.exits[done.returncode] = self.stats.exits.get(done.returncode, 0) + 1
        if done.returncode not in (0, 1, 2):
            self.findings.append(Finding("exit code", args, f"exit {done.returncode}: {output[-2000:]}", inputs))
            return None
        for bad in ("Traceback", "internal error"):
            if bad in output:
                self.findings.append(Finding(bad.lower(), args, output[-2000:], inputs))
                return None
        return done.returncode, output, done.stdout.decode("utf-8", "replace")

    def goal_of(self, text: str) -> str:
        """A goal with variables for some rule head of the program (a world's plan_goal is planned instead)."""
        heads = re.findall(r"^([a-z]\w*)\(([^()]*)\)\s*:-", text, re.M)
        if not heads:
            return "p(X)"
        pred, args = self.rng.choice(heads)
        names = ["X", "Y", "Z", "W", "V", "U"]
        return f"{pred}({', '.join(names[i % 6] for i in range(args.count(',') + 1))})"

    def written_proof_checks(self, proof: Path, source: Path, args: list[str], inputs: dict[str, str]) -> None:
        if not proof.exists():
            return
        self.stats.proofs_written += 1
        result = self.crl(["check", proof.name], inputs)
        if result is not None and result[0] != 0:
            self.findings.append(Finding("proof rejected", args, f"crl wrote a proof its checker rejects: "
                                         f"{result[1][-1000:]}", inputs | {"proof.json": proof.read_text()}))

    def seed_proofs(self) -> None:
        """Proofs of the untampered programs: what proof mutations start from."""
        for source in self.files:
            copy_ = self.work / f"seed-{source.name}"
            shutil.copyfile(source, copy_)
            text = source.read_text()
            out = self.work / f"seed-{source.stem}.json"
            world = "grid" in text
            args = ["plan", copy_.name, "-o", out.name] if world else ["prove", self.goal_of(text), copy_.name,
                                                                      "-o", out.name]
            if self.crl(args, {source.name: text}) is not None and out.exists():
                self.proofs.append((copy_, json.loads(out.read_text())))

    def program_case(self) -> None:
        source = self.rng.choice(self.files)
        original = source.read_text()
        text = mutate_text(original, self.rng)
        path = self.work / "mutant.crl"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        proof = self.work / "mutant.json"
        proof.unlink(missing_ok=True)
        inputs = {"mutant.crl": text}
        commands = [["run", path.name], ["show", self.rng.choice(["ast", "clauses", "strata"]), path.name],
                    ["prove", self.goal_of(text), path.name, "-o", proof.name],
                    ["run", path.name, "-q", self.goal_of(text)]]
        if "grid" in original:
            commands += [["plan", path.name, "-o", proof.name]] * 2
        args = self.rng.choice(commands)
        result = self.crl(args, inputs)
        if result is not None and result[0] == 0 and "-o" in args:
            self.written_proof_checks(proof, path, args, inputs)

    def proof_case(self) -> None:
        program, data = self.rng.choice(self.proofs)
        path = self.work / "tampered.json"
        touched: list[tuple] = []
        if self.rng.randrange(5) == 0:
            raw = json.dumps(data)
            at = self.rng.randrange(len(raw))
            path.write_text(raw[:at] + self.rng.choice(['"', "}", "]", ",", "1e9", "-", "\\u", ""]) + raw[at + 1:])
            touched.append(("raw",))
        else:
            path.write_text(json.dumps(mutate_proof(data, self.rng, touched)))
        inputs = {"tampered.json": path.read_text(), program.name: program.read_text()}
        result = self.crl(["check", path.name], inputs)
        if result is None or result[0] != 0:
            return
        self.stats.mutants_valid += 1
        against = self.crl(["check", path.name, "--program", program.name], inputs)
        if against is None:
            return
        if against[0] != 0:
            if all(p[0] in ("axioms", "extensions") for p in touched):
                self.stats.premises_refused += 1
            else:
                self.findings.append(Finding("forged", ["check", path.name, "--program", program.name],
                                             f"a tampered proof (edited at {touched}) checks alone but not against "
                                             f"its untampered program: {against[1][-1000:]}", inputs))
            return
        goal = _atom(json.loads(path.read_text())["goal"])
        holds = self.crl(["run", program.name, "-q", goal, "--format", "json"], inputs)
        if holds is not None and (holds[0] != 0 or json.loads(holds[2])["queries"][0]["answers"] is not True):
            self.findings.append(Finding("forged", ["check", path.name, "--program", program.name],
                                         f"a tampered proof checks against its program, but its goal {goal} does not "
                                         "hold there", inputs))

    def run(self, iterations: int) -> None:
        self.seed_proofs()
        for _ in range(iterations):
            if self.proofs and self.rng.randrange(3) == 0:
                self.proof_case()
            else:
                self.program_case()


class _Timeout(BaseException):
    """Raised in the main thread when an in-process run outlives its timeout (no `except Exception` catches it)."""


def _in_process(args: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
    """`python -m crl.cli ARGS` run by `crl.cli.main` in this process, in `cwd`, its standard streams captured as a
    child's would be (UTF-8; stdout's errors surrogateescape, stderr's backslashreplace): what it printed, and its
    exit code (an exception out of `main` is printed as a traceback and is exit 1, as Python's own exit would)."""
    import traceback

    from crl.cli import main

    out, err = io.BytesIO(), io.BytesIO()
    stdout = io.TextIOWrapper(out, encoding="utf-8", errors="surrogateescape", write_through=True)
    stderr = io.TextIOWrapper(err, encoding="utf-8", errors="backslashreplace", write_through=True)

    def expire(signum, frame):
        raise _Timeout

    here = os.getcwd()
    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    try:
        os.chdir(cwd)
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            try:
                code = main(list(args))
            except SystemExit as exc:  # argparse's usage errors
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except _Timeout:
                raise
            except BaseException:
                traceback.print_exc()
                code = 1
            stdout.flush()
            stderr.flush()
    except _Timeout:
        raise subprocess.TimeoutExpired(args, timeout) from None
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
        os.chdir(here)
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def report(fuzzer: Fuzzer, out: Path | None, seconds: float) -> str:
    stats = fuzzer.stats
    exits = ", ".join(f"{code}: {count}" for code, count in sorted(stats.exits.items()))
    lines = [f"{stats.runs} crl runs in {seconds:.1f} s (exit codes {exits}); {stats.proofs_written} proofs written "
             f"and checked; {stats.mutants_valid} tampered proofs valid alone, each checked against its program "
             f"({stats.premises_refused} refused there for claiming other input facts)",
             f"{len(fuzzer.findings)} finding{'s' * (len(fuzzer.findings) != 1)}"]
    for i, finding in enumerate(fuzzer.findings):
        lines.append(f"[{i}] {finding.kind}: crl {' '.join(finding.command)}\n    {finding.detail.strip()[:500]}")
        if out is not None:
            folder = out / f"finding-{i}"
            folder.mkdir(parents=True, exist_ok=True)
            for name, text in finding.inputs.items():
                (folder / name).write_text(text, encoding="utf-8", errors="surrogatepass")
            (folder / "command.txt").write_text("crl " + " ".join(finding.command) + "\n" + finding.detail + "\n")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--iterations", type=int, default=200, help="mutants to run (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="random seed: the same seed makes the same mutants")
    parser.add_argument("--timeout", type=float, default=20.0, help="seconds a crl run may take (default 20)")
    parser.add_argument("--files", nargs="+", type=Path, help="programs to mutate (default examples/ and worlds/)")
    parser.add_argument("--out", type=Path, help="keep each finding's inputs in this folder")
    args = parser.parse_args(argv)
    if args.iterations < 0:
        parser.error("--iterations must be 0 or more")
    files = [f.resolve() for f in args.files] if args.files else \
        sorted((ROOT / "examples").glob("*.crl")) + sorted((ROOT / "worlds").glob("*.crl"))
    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="crl-fuzz-") as work:
        fuzzer = Fuzzer(files, Path(work), args.timeout, random.Random(args.seed))
        fuzzer.run(args.iterations)
        print(report(fuzzer, args.out, time.perf_counter() - started))
    return 1 if fuzzer.findings else 0


if __name__ == "__main__":
    sys.exit(main())
