"""What the command-line tests share: running `smo-codegen` as a user does (a fresh
interpreter, warnings shown) or in this process, and the one check every refusal passes
(exit status 2, one line on stderr, no traceback, every file as before)."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import signal
import subprocess
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from codegen.cli import generate
from codegen.cli.smo_codegen import main

HEADER = "t,x,p_r,p_l"

#: A machine of its own L, actuator and oil column, far from the defaults.
MINE = ("[plant]\nm = 50.0\nA = 0.005\n\n[sta]\nL = 40.0\n\n[actuator]\nomega_v = 600.0\n"
        "zeta_v = 0.7\n")


def smo_codegen(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """`smo-codegen ARGS` in `cwd`, with warnings enabled however the caller's are set."""
    env = {**os.environ, "PYTHONWARNINGS": "default"}
    return subprocess.run([sys.executable, "-m", "codegen.cli.smo_codegen", *args], cwd=cwd,
                          capture_output=True, text=True, check=False, env=env, timeout=600)


def in_process(args: list[str], cwd: Path,
               entry: Callable[[list[str]], int] = main) -> subprocess.CompletedProcess:
    """`smo-codegen ARGS` (or another entry point) run in this process in `cwd`, with what
    `smo_codegen` gives: the exit status, stdout, and stderr with the warnings raised (each
    once per place, as PYTHONWARNINGS=default shows them) written after the command's own
    lines; help wrapped at 80 columns, as on a pipe. For the tests whose subject is what a
    command says and writes, not the interpreter it starts in: a fresh interpreter spends
    two seconds importing. Ctrl-C during the command stops the test run."""
    out, err = io.StringIO(), io.StringIO()
    previous = os.getcwd()
    with warnings.catch_warnings(record=True) as raised, pytest.MonkeyPatch.context() as patch:
        warnings.simplefilter("default")  # catch_warnings starts each place's record afresh
        patch.setenv("COLUMNS", os.environ.get("COLUMNS", "80"))
        os.chdir(cwd)
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                try:
                    code = entry(list(args))
                except SystemExit as stop:  # argparse's usage errors and --help
                    code = stop.code if isinstance(stop.code, int) else int(stop.code is not None)
        finally:
            os.chdir(previous)
    if code == 128 + signal.SIGINT:  # the command's own report of an interrupt
        raise KeyboardInterrupt
    for w in raised:
        err.write(warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line))
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def script_in_process(argv: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """The console script argv[0] (`generate` or `smo-codegen`) with argv[1:], run by
    `in_process`: what a command line in a file (a regenerate line, a CI job) runs."""
    entries = {"generate": generate.main, "smo-codegen": main}
    return in_process(argv[1:], cwd, entries[argv[0]])


def script(name: str) -> str:
    """The installed console script `name` (`generate`, `smo-codegen`)."""
    found = shutil.which(name)
    assert found, f"the console script `{name}` is not installed (pip install -e .)"
    return found


def one_line_refusal(result: subprocess.CompletedProcess) -> str:
    """The single stderr line of a refusal (exit 2, no traceback, no warning)."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr and "Warning" not in result.stderr, result.stderr
    return lines[0]


def tree(directory: Path) -> dict[str, object]:
    """Every entry below `directory` (directories as None), hidden temporaries included; a
    file over 16 MB by its size and modification time rather than its bytes."""
    def content(p: Path) -> object:
        if not p.is_file():
            return None
        status = p.stat()
        return p.read_bytes() if status.st_size < 2**24 else (status.st_size, status.st_mtime_ns)

    if not directory.exists():
        return {}
    return {str(p.relative_to(directory)): content(p) for p in sorted(directory.rglob("*"))}


def refused(capsys, argv: list[str], where: Path, entry=main) -> str:
    """Run `smo-codegen argv` (or another entry point) in this process: exit 2, nothing on
    stdout, one stderr line, `where` unchanged; the line."""
    before = tree(where)
    capsys.readouterr()
    code = entry(argv)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert out == "", out
    assert tree(where) == before
    return lines[0]


def recording_text(count: int = 40, t0: float = 0.0, fs: float = 2000.0,
                   extra: str = "") -> str:
    """A valid recording of `count` samples (x and the pressures constant), then `extra`."""
    t = t0 + np.arange(count) / fs
    rows = [f"{float(ti)!r},0.1,8000000.0,8000000.0" for ti in t]
    return "\n".join([HEADER, *rows]) + "\n" + extra
