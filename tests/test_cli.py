"""The command line's contract with its user: one table of exit codes followed by every command,
every output that cannot be written reported as such, and no option silently ignored."""

from __future__ import annotations

import io
import json
import os
import re
import shutil
import site
import stat
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

from crl import cli

ROOT = Path(__file__).resolve().parents[1]
GRAPH = ROOT / "examples" / "graph.crl"
WORLDS = ROOT / "worlds"


def crl(*args, python: str = sys.executable, **kwargs) -> subprocess.CompletedProcess:
    """The command in its own process, as a user runs it; stdout and stderr captured unless given."""
    streams = {"stdout": subprocess.PIPE, "stderr": subprocess.PIPE}
    return subprocess.run([python, "-m", "crl.cli", *map(str, args)], text=True, **(streams | kwargs))


def test_the_readme_and_help_give_the_exit_codes_of_the_code():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    table = {int(code): meaning.strip() for code, meaning in re.findall(r"^\| (\d+) \| (.+) \|$", section, re.M)}
    assert table == cli.EXIT_CODES
    help_text = cli.build_parser().format_help()
    listed = dict(re.findall(r"^  (\d+) +(.+)$", help_text.split("exit codes:", 1)[1], re.M))
    assert {int(code): meaning for code, meaning in listed.items()} == cli.EXIT_CODES


@pytest.mark.parametrize("args", [
    ["prove", "path(d, a)", GRAPH],
    ["explain", GRAPH, "--goal", "path(d, a)"],
    ["plan", WORLDS / "unsolvable.crl"],
    ["compare", WORLDS / "unsolvable.crl", "--episodes", "5", "--seeds", "1"],
    ["explain", WORLDS / "unsolvable.crl"],
])
def test_a_no_is_exit_1_in_every_command(args, capsys):
    assert cli.main([str(a) for a in args]) == 1
    assert "Traceback" not in capsys.readouterr().err


# Output that cannot be written -----------------------------------------------------------------------------

def _full_disk_commands(tmp: Path) -> list[list]:
    proof = tmp / "proof.json"
    assert cli.main(["prove", "path(a, d)", str(GRAPH), "-o", str(proof)]) == 0
    return [["run", GRAPH], ["show", "joins", GRAPH], ["prove", "path(a, d)", GRAPH],
            ["plan", WORLDS / "paper.crl"], ["compare", WORLDS / "paper.crl", "--episodes", "20", "--seeds", "1"],
            ["explain", GRAPH, "--goal", "path(a, d)"], ["explain", proof], ["check", proof]]


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full on this system")
def test_stdout_to_a_full_disk_is_exit_2_in_every_command(tmp_path, capsys):
    for args in [*_full_disk_commands(tmp_path), ["--help"], ["--version"], ["run", "--help"]]:
        with open("/dev/full", "w") as full:
            done = crl(*args, stdout=full, stderr=subprocess.PIPE)
        assert (done.returncode, done.stderr) == (2, "error[usage_error]: cannot write <stdout>: No space left "
                                                     "on device\n"), args


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="no /dev/full on this system")
def test_the_standalone_checker_to_a_full_disk_is_exit_2(tmp_path):
    proof = tmp_path / "proof.json"
    assert cli.main(["prove", "path(a, d)", str(GRAPH), "-o", str(proof)]) == 0
    with open("/dev/full", "w") as full:
        done = subprocess.run([sys.executable, "-m", "crl.checker", str(proof)], stdout=full, stderr=subprocess.PIPE,
                              text=True)
    assert (done.returncode, done.stderr) == (2, "error: cannot write <stdout>: No space left on device\n")


def test_files_that_cannot_be_written_are_exit_2(tmp_path):
    existing = tmp_path / "results"
    existing.write_text("kept\n")
    cases = [
        (["prove", "path(a, d)", GRAPH, "-o", tmp_path], f"cannot write {tmp_path}: Is a directory"),
        (["prove", "path(a, d)", GRAPH, "-o", tmp_path / "no" / "p.json"],
         f"cannot write {tmp_path / 'no' / 'p.json'}: No such file or directory"),
        (["plan", WORLDS / "paper.crl", "--svg", tmp_path], f"cannot write {tmp_path}: Is a directory"),
        (["compare", WORLDS / "paper.crl", "--out", existing], f"cannot write {existing}: it is a file"),
    ]
    if Path("/proc/self").is_dir():
        cases.append((["prove", "path(a, d)", GRAPH, "-o", "/proc/crl-test.json"], "cannot write /proc/crl-test.json: "))
    for args, message in cases:
        done = crl(*args)
        assert done.returncode == 2 and message in done.stderr and "Traceback" not in done.stderr, (args, done.stderr)
    assert existing.read_text() == "kept\n"


def test_a_file_size_limit_is_exit_2_and_leaves_the_old_file(tmp_path):
    old = tmp_path / "proof.json"
    old.write_text("old\n")
    limited = f"ulimit -f 2; exec {sys.executable} -m crl.cli"
    for redirect in (f"-o {old}", f"--format json > {tmp_path / 'stdout.json'}"):
        done = subprocess.run(["bash", "-c", f"{limited} prove 'path(a, d)' {GRAPH} {redirect}"], capture_output=True,
                              text=True)
        assert done.returncode == 2 and "File too large" in done.stderr, (redirect, done.stderr)
    assert old.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["proof.json", "stdout.json"]  # no temporary file left


def _as_another_user() -> dict:
    """`crl()` arguments that run it as a user other than root (root may write anywhere), or a skip."""
    if os.geteuid() != 0:
        return {}
    # This interpreter may live where nobody cannot read (a venv over /root/.pyenv): try the system's too.
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(ROOT), *site.getsitepackages()])}
    for python in dict.fromkeys(filter(None, [sys.executable, shutil.which(version, path="/usr/bin:/usr/local/bin")])):
        try:
            probe = subprocess.run([python, "-c", "import crl.cli"], user="nobody", env=env, capture_output=True)
        except (OSError, KeyError):  # cannot execute it, or there is no user nobody
            continue
        if probe.returncode == 0:
            return {"user": "nobody", "env": env, "python": python}
    pytest.skip("running as root, and no python here can run crl as the user nobody")


def test_a_read_only_directory_is_exit_2():
    kwargs = _as_another_user()
    with tempfile.TemporaryDirectory() as scratch:  # not tmp_path: pytest keeps its folders private to their user
        folder = Path(scratch) / "ro"
        folder.mkdir()
        folder.chmod(0o555)
        Path(scratch).chmod(0o755)
        done = crl("prove", "path(a, d)", GRAPH, "-o", folder / "p.json", **kwargs)
    assert done.returncode == 2 and f"cannot write {folder / 'p.json'}: Permission denied" in done.stderr, done.stderr


def test_o_writes_through_a_symbolic_link_and_into_a_fifo(tmp_path, capsys):
    target = tmp_path / "target.json"
    link = tmp_path / "link.json"
    link.symlink_to(target)
    assert cli.main(["prove", "path(a, d)", str(GRAPH), "-o", str(link)]) == 0
    assert link.is_symlink() and cli.main(["check", str(target)]) == 0
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    assert cli.main(["prove", "path(a, d)", str(GRAPH), "-o", str(fifo)]) == 0
    reader.join(10)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert json.loads(received[0])["format"] == "crl-proof"


def test_created_files_honour_the_umask_and_existing_files_keep_their_mode(tmp_path, capsys):
    old_mask = os.umask(0o027)
    try:
        new, kept = tmp_path / "new.json", tmp_path / "kept.json"
        kept.write_text("{}")
        kept.chmod(0o604)
        for path in (new, kept):
            assert cli.main(["prove", "path(a, d)", str(GRAPH), "-o", str(path)]) == 0
        svg = tmp_path / "plan.svg"
        assert cli.main(["plan", str(WORLDS / "paper.crl"), "--svg", str(svg)]) == 0
    finally:
        os.umask(old_mask)
    assert [stat.S_IMODE(p.stat().st_mode) for p in (new, kept, svg)] == [0o640, 0o604, 0o640]


def test_two_outputs_to_one_file_are_refused_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    assert cli.main(["plan", str(WORLDS / "paper.crl"), "--svg", "p.json", "-o", "sub/../p.json"]) == 2
    assert "two outputs to one file" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [tmp_path / "sub"]


def test_all_answers_go_to_one_bundle_that_both_checkers_read(tmp_path, capsys):
    bundle = tmp_path / "all.json"
    assert cli.main(["prove", "path(a, X)", str(GRAPH), "--all", "-o", str(bundle)]) == 0
    data = json.loads(bundle.read_text())
    assert data["format"] == "crl-proof-bundle" and len(data["proofs"]) == 4
    capsys.readouterr()
    assert cli.main(["check", str(bundle), "--program", str(GRAPH)]) == 0
    assert capsys.readouterr().out.count(": valid: path(a,") == 4
    alone = subprocess.run([sys.executable, "-m", "crl.checker", str(bundle)], capture_output=True, text=True)
    assert alone.returncode == 0 and alone.stdout.count(": valid: ") == 4
    data["proofs"][2]["nodes"][-1]["fact"]["args"][1] = "zz"
    bundle.write_text(json.dumps(data))
    assert cli.main(["check", str(bundle)]) == 1
    assert "proof 3 of 4: invalid" in capsys.readouterr().out
    alone = subprocess.run([sys.executable, "-m", "crl.checker", str(bundle)], capture_output=True, text=True)
    assert alone.returncode == 1 and "proof 3 of 4: invalid" in alone.stdout


# No option ignored ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["compare", WORLDS / "paper.crl", "--episodes", "0"], "--episodes needs at least 1, got 0"),
    (["compare", WORLDS / "paper.crl", "--seeds", "99999999999999999999999"], "--seeds needs 1 to 10000"),
    (["compare", WORLDS / "paper.crl", "--seeds", "0"], "--seeds needs 1 to 10000, got 0"),
    (["show", "ast", GRAPH, "--code"], "--code prints the generated Python of joins, not of ast"),
    (["explain", WORLDS / "paper.crl", "--goal", "at(1, 1, 0)"], "--goal is for a program without a grid block"),
    (["prove", "path(a, d)", GRAPH, "-o", ""], "an empty file name was given for an output"),
    (["plan", WORLDS / "paper.crl", "--svg", ""], "an empty file name was given for an output"),
    (["compare", WORLDS / "paper.crl", "--out", ""], "an empty file name was given for an output"),
    (["plan", WORLDS / "paper.crl", "--via", ""], "--via needs at least one subgoal"),
    (["plan", WORLDS / "paper.crl", "--via", ";;"], "--via needs at least one subgoal"),
    (["prove", "path(a, X); path(b, Y)", GRAPH, "--all"], "--all proves every answer of one goal"),
])
def test_options_that_cannot_be_honoured_are_refused(args, message, capsys):
    assert cli.main([str(a) for a in args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_explain_a_proof_file_refuses_a_goal(tmp_path, capsys):
    proof = tmp_path / "proof.json"
    assert cli.main(["prove", "path(a, d)", str(GRAPH), "-o", str(proof)]) == 0
    assert cli.main(["explain", str(proof), "--goal", "path(a, b)"]) == 2
    assert "is a proof file, which has its goal" in capsys.readouterr().err


def test_count_follows_the_format(capsys):
    assert cli.main(["run", str(GRAPH), "--count", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert cli.main(["run", str(GRAPH), "--format", "json"]) == 0
    full = json.loads(capsys.readouterr().out)
    assert data == {"queries": [{"query": q["query"], "answers": len(q["answers"])} for q in full["queries"]]}
    assert cli.main(["run", str(GRAPH), "--format", "json", "--all"]) == 0
    relations = json.loads(capsys.readouterr().out)["relations"]
    assert cli.main(["run", str(GRAPH), "--count", "--format", "csv", "--all"]) == 0
    rows = capsys.readouterr().out.splitlines()
    counts = rows[rows.index("relation,facts") + 1:]
    assert rows[0] == "query,answers" and counts == [f"{p},{len(facts)}" for p, facts in relations.items()]


def test_compare_out_without_matplotlib_fails_before_any_training(tmp_path, monkeypatch, capsys):
    from crl.planning import experiment

    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib now raises ImportError
    monkeypatch.setattr(experiment, "compare", lambda *a, **k: pytest.fail("trained before checking for figures"))
    assert cli.main(["compare", str(WORLDS / "paper.crl"), "--out", str(tmp_path / "out")]) == 2
    assert "pip install 'crl[plot]'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


# Large worlds ------------------------------------------------------------------------------------------------

def _corridor(tmp_path, width: int) -> Path:
    world = tmp_path / "wide.crl"
    world.write_text("grid {\n" + "#" * width + "\n#S" + "." * (width - 4) + "G#\n" + "#" * width + "\n}\n")
    return world


def test_a_large_map_is_printed_only_on_request(tmp_path, capsys):
    from crl import api

    wide = _corridor(tmp_path, api.LARGE_MAP + 1)
    assert cli.main(["plan", str(wide)]) == 0
    out = capsys.readouterr().out
    assert "#" * 10 not in out and f"(the {api.LARGE_MAP + 1}x3 map is not shown; --map prints it)" in out
    assert f"total: {api.LARGE_MAP - 2} moves" in out
    assert cli.main(["plan", str(wide), "--map"]) == 0
    assert "#" * (api.LARGE_MAP + 1) in capsys.readouterr().out
    small = _corridor(tmp_path, api.LARGE_MAP)
    assert cli.main(["plan", str(small)]) == 0
    assert "#" * api.LARGE_MAP in capsys.readouterr().out
    assert cli.main(["plan", str(small), "--no-map"]) == 0
    assert "#" * 10 not in capsys.readouterr().out


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_long_plan_shows_the_time_taken_on_a_terminal_only():
    from crl import api

    for stream, shown in ((_Terminal(), True), (io.StringIO(), False)):
        with api.elapsed(stream, "planning", after=0.05):
            time.sleep(0.3)
        text = stream.getvalue()
        assert ("\rplanning: 0 s" in text) is shown, text
        assert text.endswith("\r") is shown  # the line is cleared at the end
    quick = _Terminal()
    with api.elapsed(quick, "planning", after=5):
        pass
    assert quick.getvalue() == ""


def test_the_console_script_writes_and_flushes_everything_before_it_ends_the_process(tmp_path):
    # `crl.cli:entry` ends with os._exit, skipping the interpreter's teardown: the same bytes on
    # stdout and in the files as `main` gives, and the same exit codes.
    entry = [sys.executable, "-c", "from crl.cli import entry; entry()"]
    for args, code in ((["plan", WORLDS / "maze.crl", "--format", "json", "-o", tmp_path / "{}.json"], 0),
                       (["plan", WORLDS / "unsolvable.crl"], 1),
                       (["prove", "path(d, a)", GRAPH, "-o", tmp_path / "{}.json"], 1),
                       (["prove", "path(a, d)", GRAPH, "-o", tmp_path / "{}.json"], 0),
                       (["plan", WORLDS / "maze.crl", "--no-such-option"], 2)):
        runs = {}
        for name, launcher in (("entry", entry), ("main", [sys.executable, "-m", "crl.cli"])):
            cmd = [*launcher, *(str(a).format(name) for a in args)]
            runs[name] = subprocess.run(cmd, capture_output=True, text=True)
            assert runs[name].returncode == code, (cmd, runs[name].stderr)
        assert runs["entry"].stdout.replace("entry.json", "main.json") == runs["main"].stdout
        assert runs["entry"].stderr.replace("-c", "__main__.py") == runs["main"].stderr
        if code == 0 and "-o" in args:
            written = (tmp_path / "entry.json").read_text(encoding="utf-8")
            assert written == (tmp_path / "main.json").read_text(encoding="utf-8") and written.endswith("\n")
            assert cli.main(["check", str(tmp_path / "entry.json")]) == 0
        for name in runs:
            (tmp_path / f"{name}.json").unlink(missing_ok=True)


def test_the_console_script_is_the_entry_that_flushes_and_main_returns():
    import tomllib

    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"]
    assert scripts["crl"] == "crl.cli:entry"
    assert cli.main(["plan", str(WORLDS / "maze.crl")]) == 0  # returns, does not end the process
