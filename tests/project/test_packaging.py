"""Installs: a non-editable one finds its templates and generates the same files; README's
quick start, without extras, in a fresh venv, runs every command."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT


def test_non_editable_install_generates_identical_files(tmp_path):
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                    "--target", str(target), str(ROOT)],
                   check=True, capture_output=True)
    assert (target / "codegen" / "templates" / "c_common" / "estimator.h.jinja").is_file()
    work = tmp_path / "elsewhere"
    work.mkdir()
    code = ("import sys; sys.path.insert(0, sys.argv[1]); from codegen.cli.generate import main; "
            "raise SystemExit(main(['--target', 'all', '--out', 'out']))")
    subprocess.run([sys.executable, "-c", code, str(target)], cwd=work, check=True,
                   capture_output=True, env={"PATH": "/usr/bin:/bin"})
    made = {p.relative_to(work / "out"): p.read_text() for p in (work / "out").rglob("*.[ch]")}
    committed = {p.relative_to(ROOT / "generated"): p.read_text()
                 for p in (ROOT / "generated").rglob("*.[ch]")}
    assert made == committed


#: What a fresh venv must show that it does not have: the test extra, only for the suite.
TEST_ONLY = "hypothesis"


def _in_ci() -> bool:
    return bool(os.environ.get("CI"))


def _install_quick_start(venv: Path, tmp_path: Path) -> None:
    """README's first command, `python3 -m pip install -e .`, into a venv of its own. The
    venv is made without a pip of its own (this pip installs into it, `--python`): the
    same packages and entry points, without the time of installing pip. Only outside CI,
    and only when pip cannot fetch even one small dependency, is a failure a skip: the
    registry is out of reach, not the packaging wrong."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   capture_output=True)
    python = str(venv / "bin" / "python")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", python, "install",
                              "--disable-pip-version-check", "-e", "."],
                             cwd=ROOT, capture_output=True, text=True, check=False,
                             timeout=900)
    if install.returncode == 0:
        return
    if not _in_ci():
        probe = subprocess.run([sys.executable, "-m", "pip", "download", "--no-deps",
                                "--no-cache-dir", "--disable-pip-version-check", "--timeout", "15",
                                "--retries", "1", "--dest", str(tmp_path / "probe"), "tomli-w"],
                               capture_output=True, text=True, check=False, timeout=120)
        if probe.returncode != 0:
            pytest.skip("pip cannot reach the package registry (pip download tomli-w failed: "
                        f"{probe.stderr.strip().splitlines()[-1:]}); in CI this test fails")
    pytest.fail(f"pip install -e . into a fresh venv failed:\n{install.stdout}\n"
                f"{install.stderr}")


@pytest.mark.slow  # about a minute of pip install, then a minute of commands
def test_quick_start_in_a_fresh_venv_without_extras_runs_every_command(tmp_path):
    """README's quick start with no extras gives every command of `smo-codegen`: each
    subcommand's --help, a short simulate (the reference, q31 compiled through cffi, and the
    ST run by the blark-based executor), tune with and without a recording, generate and
    verify, in a directory outside the checkout."""
    venv = tmp_path / "venv"
    _install_quick_start(venv, tmp_path)
    bin_dir = venv / "bin"
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env |= {"PATH": f"{bin_dir}{os.pathsep}{env.get('PATH', '/usr/bin:/bin')}",
            "SMO_CFFI_CACHE": str(tmp_path / "cffi")}  # compiled here, not reused
    work = tmp_path / "work"
    work.mkdir()

    def run(*argv: str) -> str:
        done = subprocess.run([str(bin_dir / argv[0]), *argv[1:]], cwd=work, env=env,
                              capture_output=True, text=True, check=False, timeout=600)
        assert done.returncode == 0, f"{' '.join(argv)}: exit {done.returncode}\n{done.stderr}"
        return done.stdout

    extra = subprocess.run([str(bin_dir / "python"), "-c", f"import {TEST_ONLY}"], env=env,
                           capture_output=True, check=False)
    assert extra.returncode != 0, f"the fresh venv has {TEST_ONLY}: not a venv without extras"
    top = run("smo-codegen", "--help")
    commands = ("generate", "tune", "simulate", "bench", "verify")
    assert all(c in top for c in commands), top
    for command in commands:
        assert run("smo-codegen", command, "--help").startswith(f"usage: smo-codegen {command}")
    assert run("generate", "--help").startswith("usage: generate")

    run("smo-codegen", "simulate", "--duration", "1", "--target", "reference", "q31",
        "st-lreal", "--save-recording", "rec.csv", "--out", "sim")
    rows = (work / "sim" / "metrics.csv").read_text().splitlines()
    assert {r.split(",")[0] for r in rows[1:]} == {"reference", "q31", "st-lreal"}
    assert all((work / "sim" / f"{p}.png").stat().st_size > 5000
               for p in ("velocity", "force", "force_error"))

    # eq. (10) at the envelope's L: the defaults' ranges.a = +-10 m/s^2
    assert "k2 = 1.1 L = 11," in run("smo-codegen", "tune")
    # tune needs at least 3 s of data: a recording of its own, through the reference alone
    run("smo-codegen", "simulate", "--duration", "4", "--target", "reference",
        "--save-recording", "rec4.csv", "--out", "sim4")
    run("smo-codegen", "tune", "--recording", "rec4.csv", "--write", "tuned.toml")
    assert "L = " in (work / "tuned.toml").read_text()

    run("generate", "--target", "all", "--out", "gen")
    made = {p.relative_to(work / "gen"): p.read_bytes() for p in (work / "gen").rglob("*")
            if p.is_file()}
    committed = {p.relative_to(ROOT / "generated"): p.read_bytes()
                 for p in (ROOT / "generated").rglob("*") if p.is_file()}
    assert made == committed
    verdict = run("smo-codegen", "verify", "--generated", "gen", "--target", "q31",
                  "--recording", "rec.csv")
    assert "PASS: every field equal within its limit" in verdict, verdict
