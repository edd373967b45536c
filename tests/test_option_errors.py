"""A bad option is bad input like any other (docs/robustness.md):
through the command lines' entry points, every command and subcommand prints exactly one
line on stderr that names the option, what was given and what is allowed, and exits with
status 2 (argparse's own usage block was five to eight lines)."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from codegen.cli import generate, smo_codegen

TARGETS = "float64, float32, q31, st-lreal, st-real"
CASES = [
    (["generate", "--target", "bogus"],
     f"generate: error: --target bogus: allowed {TARGETS}, all"),
    (["smo-codegen", "bogus"],
     "smo-codegen: error: COMMAND bogus: allowed generate, tune, simulate, bench, verify"),
    (["generate", "--target", "q31", "--testbench", "--samples", "many"],
     "generate: error: --samples many: allowed an integer"),
    (["smo-codegen", "generate", "--target", "q31", "--estimator", "pid"],
     "smo-codegen generate: error: --estimator pid: allowed sta, hosm, all"),
    (["smo-codegen", "tune", "--estimator", "pid"],
     "smo-codegen tune: error: --estimator pid: allowed sta, hosm, both"),
    (["smo-codegen", "simulate", "--target", "q15"],
     f"smo-codegen simulate: error: --target q15: allowed reference, {TARGETS}"),
    (["smo-codegen", "bench", "--config"],
     "smo-codegen bench: error: --config: expected one argument"),
    (["smo-codegen", "verify", "--generated", "g", "--target", "q31", "--core", "m7"],
     "smo-codegen verify: error: --core m7: allowed host, m0, m3, m4"),
]


THROUGH_THE_SCRIPTS = {"generate --target bogus", "smo-codegen verify --generated g"}
IDS = [" ".join(c[0][:3]) for c in CASES]


@pytest.mark.parametrize(("argv", "expected"), CASES, ids=IDS)
def test_a_bad_option_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, argv, expected):
    """The review's two cases through the installed scripts; the others through the same
    entry points in this process (each script start costs seconds of imports)."""
    monkeypatch.chdir(tmp_path)
    if " ".join(argv[:3]) in THROUGH_THE_SCRIPTS:
        command = shutil.which(argv[0])
        assert command, f"the console script `{argv[0]}` is not installed"
        result = subprocess.run([command, *argv[1:]], capture_output=True, text=True,
                                check=False)
        status, out, err = result.returncode, result.stdout, result.stderr
    else:
        entry = {"generate": generate.main, "smo-codegen": smo_codegen.main}[argv[0]]
        with pytest.raises(SystemExit) as exited:
            entry(argv[1:])
        status, (out, err) = exited.value.code, capsys.readouterr()
    assert status == 2, err
    assert err.splitlines() == [expected]
    assert out == ""
    assert list(tmp_path.iterdir()) == []
