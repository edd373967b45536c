"""Every file a command writes is all old or all new, and never an input: a target that
cannot be replaced (a directory in its way, a read-only or immutable file, a rename that
fails) leaves every file as it was; an output that is an input, by any name, is refused
before any work; SIGINT or SIGTERM at any point of a write leaves every file as it was or
every file new, and the command ends with one line and exit status 128 + the signal's number
(130 for Ctrl-C); a later run cleans up what a killed run left (codegen/output.py)."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

import codegen.output
from codegen.cli import generate
from codegen.cli.smo_codegen import main
from codegen.errors import UserError
from codegen.output import check_not_inputs, write_files
from codegen.records.recording import save_csv
from firmware_sim.world.scenarios import PAPER_SCENARIOS
from tests.cli.helpers import recording_text, refused, script, tree
from tests.conftest import default_config

HEAVY = "[ranges]\nx = [0, 0.3]\n"
PRESS = Path(__file__).resolve().parents[2] / "examples" / "press"

# --- all or nothing ---------------------------------------------------------------------------

def _generated(out: Path) -> None:
    assert main(["generate", "--target", "float64", "--out", str(out)]) == 0
    (out / "float64" / "sta_observer.h").write_text("/* an older header */\n")


def _in_the_way(out: Path, relative: str) -> None:
    (out / relative).unlink(missing_ok=True)
    (out / relative).mkdir(parents=True)
    (out / relative / "keep").write_text("mine\n")


def _a_file_in_the_way(out: Path) -> None:
    """float64/ generated, float32/ a file: `--target all` cannot make float32/."""
    _generated(out)
    (out / "float32").write_text("a file where a directory should be\n")


def _recording(out: Path) -> str:
    out.mkdir(parents=True, exist_ok=True)
    path = out.parent / "rec.csv"
    path.write_text(recording_text())
    return str(path)


HALF_WRITTEN = {
    # name: (prepare(out) -> extra argv, argv before the extra, fragment of the message)
    "generate: a directory where a file goes": (
        lambda out: (_generated(out), _in_the_way(out, "float64/sta_observer.c"))[-1] or [],
        ["generate", "--target", "float64"], "sta_observer.c: it is a directory"),
    "generate: a file where a directory goes (float64/ not changed either)": (
        lambda out: _a_file_in_the_way(out) or [], ["generate", "--target", "all"], "float32"),
    "simulate: metrics.csv is a directory": (
        lambda out: _in_the_way(out, "metrics.csv") or [],
        ["simulate", "--duration", "0.05"], "metrics.csv: it is a directory"),
    "simulate: --save-recording is a directory": (
        lambda out: _in_the_way(out, "rec.csv") or ["--save-recording", str(out / "rec.csv")],
        ["simulate", "--duration", "0.05"], "rec.csv: it is a directory"),
    "tune: --plot names a directory": (
        lambda out: (_in_the_way(out, "cost_sta.png"),
                     ["--recording", _recording(out), "--plot", str(out / "cost.png")])[1],
        ["tune"], "cost_sta.png: it is a directory"),
    "tune: --write names a directory": (
        lambda out: _in_the_way(out, "tuned.toml") or ["--write", str(out / "tuned.toml")],
        ["tune"], "tuned.toml: it is a directory"),
    "bench: --out names a directory, refused before the bench runs": (
        lambda out: _in_the_way(out, "bench.json") or ["--out", str(out / "bench.json")],
        ["bench", "--quick"], "bench.json: it is a directory"),
}


@pytest.mark.parametrize("case", list(HALF_WRITTEN))
def test_a_target_that_cannot_be_replaced_changes_nothing(tmp_path, capsys, case):
    prepare, argv, fragment = HALF_WRITTEN[case]
    out = tmp_path / "out"
    extra = prepare(out)
    uses_out = argv[0] in ("generate", "simulate")
    line = refused(capsys, [*argv, *(["--out", str(out)] if uses_out else []), *extra], out)
    assert fragment in line and "nothing was changed" in line, line


@pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("chattr"),
                    reason="chattr +i needs root")
def test_an_immutable_file_changes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    _generated(out)
    locked = out / "float64" / "sta_observer.c"
    locked.write_text("/* older */\n")
    if subprocess.run(["chattr", "+i", str(locked)], check=False).returncode != 0:
        pytest.skip("this file system has no immutable flag")
    try:
        line = refused(capsys, ["generate", "--target", "float64", "--out", str(out)], out)
        assert "sta_observer.c" in line and "nothing was changed" in line
    finally:
        subprocess.run(["chattr", "-i", str(locked)], check=True)


@pytest.mark.parametrize("failing", [1, 2, 3, 4])
def test_a_rename_that_fails_midway_is_rolled_back(tmp_path, monkeypatch, failing):
    """Whichever rename fails (backup or new file), every file is as before, no temporary."""
    (tmp_path / "a").write_text("old a\n")
    (tmp_path / "b").write_text("old b\n")
    before = tree(tmp_path)
    real, calls = os.replace, []

    def replace(source, target):
        calls.append(target)
        if len(calls) == failing:
            raise PermissionError(1, "Operation not permitted", str(target))
        real(source, target)

    monkeypatch.setattr(os, "replace", replace)
    with pytest.raises(UserError, match="nothing was changed"):
        write_files({tmp_path / "a": "new a\n", tmp_path / "b": "new b\n",
                     tmp_path / "new" / "c": "c\n"})
    assert tree(tmp_path) == before


@contextlib.contextmanager
def read_only(directory: Path):
    """Make `directory` (with its contents) read-only for this process, even as root: a
    read-only tmpfs holding a copy, or chmod for other users."""
    if os.geteuid() != 0:
        modes = {p: p.stat().st_mode for p in [directory, *directory.rglob("*")]}
        for p in modes:
            p.chmod(0o555 if p.is_dir() else 0o444)
        try:
            yield
        finally:
            for p, mode in modes.items():
                p.chmod(mode)
        return
    saved = {p.relative_to(directory): p.read_bytes() for p in directory.rglob("*")
             if p.is_file()}
    mounted = subprocess.run(["mount", "-t", "tmpfs", "tmpfs", str(directory)],
                             capture_output=True, check=False)
    if mounted.returncode != 0:
        pytest.skip(f"root cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    try:
        for relative, data in saved.items():
            (directory / relative).parent.mkdir(parents=True, exist_ok=True)
            (directory / relative).write_bytes(data)
        subprocess.run(["mount", "-o", "remount,ro", str(directory)], check=True)
        yield
    finally:
        subprocess.run(["umount", str(directory)], check=True)


def test_a_read_only_generated_directory_is_left_as_it_was(tmp_path, capsys):
    out = tmp_path / "generated"
    (out / "float32").mkdir(parents=True)
    (out / "float32" / "sta_observer.h").write_text("/* an older header */\n")
    with read_only(out):
        line = refused(capsys, ["--target", "float32", "--out", str(out)], out,
                       entry=generate.main)
        assert "cannot write files to" in line and "nothing was changed" in line, line


def test_an_output_path_that_is_a_file_is_refused(tmp_path, capsys):
    (tmp_path / "o").write_text("not a directory\n")
    line = refused(capsys, ["--target", "float64", "--out", str(tmp_path / "o")], tmp_path,
                   entry=generate.main)
    assert "Not a directory" in line and "nothing was changed" in line, line


def test_an_output_path_under_a_file_is_refused(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    line = refused(capsys, ["--target", "float64", "--out", str(blocker / "generated")],
                   tmp_path, entry=generate.main)
    assert "Not a directory" in line, line


# --- an output that is an input -----------------------------------------------------------

@pytest.fixture
def files(tmp_path: Path, monkeypatch) -> Path:
    """r.csv (a recording), c.toml (a configuration), link.toml -> c.toml, hard.csv (a hard
    link of r.csv), and g/float64/ generated from the default configuration."""
    monkeypatch.chdir(tmp_path)
    Path("r.csv").write_text(recording_text())
    Path("c.toml").write_text(HEAVY)
    Path("link.toml").symlink_to("c.toml")
    os.link("r.csv", "hard.csv")
    assert main(["generate", "--target", "float64", "--out", "g"]) == 0
    return tmp_path


CASES = {
    # name: (argv, the output refused, the input it is)
    "tune --curve is the --recording": (
        ["tune", "--recording", "r.csv", "--curve", "r.csv", "--estimator", "sta"],
        "r.csv", "r.csv"),
    "tune --plot is the --config": (
        ["tune", "--config", "c.toml", "--recording", "r.csv", "--plot", "c.toml",
         "--estimator", "hosm"], "c.toml", "c.toml"),
    "tune --plot is the --config through a symlink": (
        ["tune", "--config", "link.toml", "--recording", "r.csv", "--plot", "c.toml",
         "--estimator", "sta"], "c.toml", "link.toml"),
    "tune --write is the --recording through a hard link": (
        ["tune", "--recording", "hard.csv", "--write", "r.csv"], "r.csv", "hard.csv"),
    "tune --plot and --curve are one file": (
        ["tune", "--recording", "r.csv", "--plot", "x.png", "--curve", "x.png",
         "--estimator", "sta"], "x.png", "already the output x.png"),
    "verify --junit is the --recording": (
        ["verify", "--generated", "g", "--target", "float64", "--recording", "r.csv",
         "--junit", "r.csv"], "r.csv", "r.csv"),
    "verify --junit is a generated file it checks": (
        ["verify", "--generated", "g", "--target", "float64", "--junit",
         "g/float64/sta_observer.c"], "g/float64/sta_observer.c", "g/float64/sta_observer.c"),
    "simulate: metrics.csv is the --recording (a hard link)": (
        ["simulate", "--recording", "r.csv", "--out", "."], "metrics.csv", "r.csv"),
    "simulate --save-recording is the --config": (
        ["simulate", "--config", "link.toml", "--save-recording", "c.toml", "--out", "s"],
        "c.toml", "link.toml"),
    "generate: a generated file is the --config": (
        ["generate", "--target", "float64", "--config", "g/float64/sta_observer.h", "--out",
         "g"], "g/float64/sta_observer.h", "g/float64/sta_observer.h"),
    "generate: a test bench file is the --recording": (
        ["generate", "--target", "float64", "--testbench", "--recording",
         "g/float64/sta_observer_vectors.c", "--samples", "10", "--out", "g"],
        "g/float64/sta_observer_vectors.c", "g/float64/sta_observer_vectors.c"),
    "bench --out is the --config": (
        ["bench", "--quick", "--config", "c.toml", "--out", "link.toml"], "link.toml",
        "c.toml"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_an_output_that_is_an_input_is_refused(files, capsys, case):
    argv, output, source = CASES[case]
    if "--config" in argv and argv[argv.index("--config") + 1].startswith("g/"):
        Path(argv[argv.index("--config") + 1]).write_text(HEAVY)  # a configuration there
    if case.startswith("simulate: metrics.csv"):
        os.link("r.csv", "metrics.csv")
    if "g/float64/sta_observer_vectors.c" in argv:
        Path("g/float64/sta_observer_vectors.c").write_text(recording_text())
    line = refused(capsys, argv, files)
    said = source if source.startswith("already") else f"the input {source}"
    assert line.endswith(f"error: cannot write {output}: it is {said} (the same file); give "
                         "another output path; nothing was changed"), line


def test_tune_may_update_its_own_configuration(files, capsys):
    """--write FILE with --config FILE is how a configuration is tuned in place."""
    assert main(["tune", "--config", "c.toml", "--write", "c.toml"]) == 0
    assert "[sta]" in Path("c.toml").read_text()


def test_the_rule_is_by_file_not_by_name(tmp_path):
    """Different names of one file are refused; equal names of files not there yet are one
    output; a file that only looks alike is not the input."""
    (tmp_path / "a").write_text("1")
    (tmp_path / "b").write_text("1")
    with pytest.raises(UserError, match="the same file"):
        check_not_inputs([tmp_path / "a"], [tmp_path / "." / "a"])
    with pytest.raises(UserError, match="already the output"):
        check_not_inputs([], [tmp_path / "new", tmp_path / "sub" / ".." / "new"])
    check_not_inputs([tmp_path / "a", None], [tmp_path / "b", None, tmp_path / "new"])


def test_tune_write_to_a_symlink_of_the_config_names_the_link(tmp_path, capsys):
    """The link points at a regular file, so "not a regular file" would mislead. Refused
    before the design is searched, the link and its file unchanged."""
    config = tmp_path / "machine.toml"
    config.write_text((PRESS / "machine.toml").read_text())
    link = tmp_path / "link.toml"
    link.symlink_to(config.name)
    line = refused(capsys, ["tune", "--config", str(config), "--write", str(link)], tmp_path)
    assert f"cannot write {link}: it is a symbolic link (to machine.toml)" in line, line
    assert link.is_symlink()


# --- interrupts ------------------------------------------------------------------------------

SIGNALS = [signal.SIGINT, signal.SIGTERM]


@pytest.fixture
def default_sigterm():
    """SIGTERM's default action, as in a shell, whatever the test runner set."""
    previous = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    signal.signal(signal.SIGTERM, previous)


def _generate(out: Path, *extra: str) -> None:
    assert main(["generate", "--target", "float64", "--out", str(out), *extra]) == 0


@pytest.mark.parametrize("number", SIGNALS)
def test_a_signal_at_any_step_of_a_write_leaves_all_old_or_all_new(
        tmp_path, capsys, monkeypatch, default_sigterm, number):
    """The old output has the STA files of the default configuration; the new run writes
    STA and HOSM of another one (2 files replaced, 2 new). The signal is raised before each
    temporary is opened and before each rename: before the first rename the run undoes its
    temporaries (all old), after it the renames finish (all new)."""
    config = tmp_path / "heavy.toml"
    config.write_text(HEAVY)
    _generate(tmp_path / "new", "--config", str(config))
    new = tree(tmp_path / "new")
    _generate(tmp_path / "old", "--estimator", "sta")
    old = tree(tmp_path / "old")
    opens, renames = 4, 2 + 4  # temporaries; backups of the 2 old files, then 4 placements
    real_open, real_replace = open, os.replace
    for point in range(opens + renames):
        out = tmp_path / f"out{point}"
        shutil.copytree(tmp_path / "old", out)
        steps = []

        def step(point=point, steps=steps):
            if len(steps) == point:
                signal.raise_signal(number)
            steps.append(point)

        def opened(*args, step=step, **kwargs):
            mode = args[1] if len(args) > 1 else kwargs.get("mode", "r")
            if "r" not in mode:  # a temporary being written (not an input read)
                step()
            return real_open(*args, **kwargs)

        monkeypatch.setattr(codegen.output, "open", opened, raising=False)
        monkeypatch.setattr(os, "replace", lambda *a: (step(), real_replace(*a))[1])
        capsys.readouterr()
        code = main(["generate", "--target", "float64", "--config", str(config), "--out",
                     str(out)])
        monkeypatch.undo()
        err = capsys.readouterr().err
        assert code == 128 + number, (point, err)
        assert err.splitlines() == [
            f"smo-codegen generate: interrupted by {signal.Signals(number).name}; every "
            "output file is as it was or completely written"], point
        assert tree(out) == (old if point < opens else new), point


def _strace(trace: Path, *syscalls: str) -> list[str]:
    """strace of `syscalls` alone; with the seccomp filter, the command's other system calls
    (thousands while Python imports) run without stopping in the tracer."""
    names = ",".join(syscalls)
    return ["strace", "-f", "--seccomp-bpf", "-qq", "-e", "signal=none", "-o", str(trace),
            "-e", f"trace={names}"]


def _traced_pid(trace: Path, ready: Callable[[list[str]], bool],
                process: subprocess.Popen, timeout: float = 120.0) -> int:
    """The traced command's process id, once its traced calls so far satisfy `ready`."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        lines = trace.read_text().splitlines() if trace.exists() else []
        if lines and ready(lines):
            return int(lines[0].split()[0])
        assert process.poll() is None, "the command ended before the point awaited"
        time.sleep(0.02)
    raise AssertionError("timed out")


@pytest.fixture(scope="module")
def outputs(tmp_path_factory) -> Path:
    """`generate --target all` of the default configuration (old/) and of another (new/)."""
    where = tmp_path_factory.mktemp("outputs")
    (where / "heavy.toml").write_text(HEAVY)
    for out, extra in (("new", ["--config", "heavy.toml"]), ("old", [])):
        subprocess.run([script("generate"), "--target", "all", "--out", out, *extra],
                       cwd=where, check=True, capture_output=True)
    return where


@pytest.mark.skipif(not shutil.which("strace"), reason="needs strace")
@pytest.mark.parametrize("number", SIGNALS)
@pytest.mark.parametrize("after", [1, 30])
def test_the_real_command_interrupted_between_renames_writes_all_new(tmp_path, outputs,
                                                                      number, after):
    """`generate --target all` over an older output (25 files), each rename delayed by
    20 ms: the signal, sent after `after` renames to the process itself, waits for the last
    rename; the output is then byte for byte a clean run's."""
    shutil.copytree(outputs / "old", tmp_path / "out")
    shutil.copy(outputs / "heavy.toml", tmp_path)
    trace = tmp_path / "trace"
    process = subprocess.Popen(
        [*_strace(trace, "rename"), "-e", "inject=rename:delay_enter=20000",
         script("generate"), "--target", "all", "--config", "heavy.toml", "--out", "out"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    os.kill(_traced_pid(trace, lambda lines: len(lines) >= after, process), number)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 128 + number, err
    assert err.splitlines() == [f"generate: interrupted by {signal.Signals(number).name}; "
                                "every output file is as it was or completely written"]
    assert tree(tmp_path / "out") == tree(outputs / "new")


def test_a_later_run_cleans_up_what_a_killed_run_left(tmp_path):
    """A killed run (SIGKILL, power loss) leaves .NAME.tmp-PID and .NAME.old-PID: the next
    write into that directory removes the temporaries, puts back a backup whose file is
    missing and drops one whose file is there; a live process's files and other hidden
    files stay."""
    out = tmp_path / "o"
    _generate(out)
    directory = out / "float64"
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    header = directory / "sta_observer.h"
    header.rename(directory / f".sta_observer.h.old-{dead}")  # killed after the backup
    (directory / f".sta_observer.c.tmp-{dead}").write_text("half a file")
    (directory / f".hosm_observer.c.old-{dead}").write_text("an older file")
    mine = {f".sta_observer.c.tmp-{os.getpid()}": "a live process's", ".keep": "the user's",
            f".notes.txt.tmp-{dead}x": "not our pattern"}
    for name, text in mine.items():
        (directory / name).write_text(text)
    _generate(out)
    left = {p.name: p.read_text() for p in directory.iterdir() if p.name.startswith(".")}
    assert left == mine
    _generate(tmp_path / "clean")
    assert {k: v for k, v in tree(directory).items() if not k.startswith(".")} == tree(
        tmp_path / "clean" / "float64")


@pytest.mark.skipif(not shutil.which("strace"), reason="needs strace")
def test_ctrl_c_in_tune_is_one_line_and_exit_130(tmp_path):
    """Ctrl-C in the middle of the L search: one line, exit 130, nothing written."""
    save_csv(PAPER_SCENARIOS["trapezoid"](default_config(), duration=20.0), tmp_path / "r.csv")
    trace = tmp_path / "trace"
    process = subprocess.Popen(
        [*_strace(trace, "openat"), script("smo-codegen"), "tune", "--recording", "r.csv",
         "--curve", "c.csv"],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pid = _traced_pid(trace, lambda lines: any('"r.csv"' in t for t in lines), process)
    time.sleep(1.0)  # into the search
    os.kill(pid, signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    # the envelope's warnings on the defaults come first; the interrupt is one line
    assert [line for line in err.splitlines() if ": warning: " not in line] == [
        "smo-codegen tune: interrupted by SIGINT; every output file is as it was or "
        "completely written"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "trace"]


def test_ctrl_c_while_the_command_imports_is_one_line_and_130(monkeypatch, capsys):
    """SIGINT in the first seconds lands in the import of the command's module (SymPy,
    SciPy), before the command runs: one line, not a KeyboardInterrupt traceback."""
    import importlib

    def interrupted(name: str):
        raise KeyboardInterrupt

    monkeypatch.setattr(importlib, "import_module", interrupted)
    status = main(["tune", "--config", str(PRESS / "machine.toml")])
    err = capsys.readouterr().err
    assert status == 130
    assert err == "smo-codegen tune: interrupted by SIGINT before it started; nothing was written\n"
