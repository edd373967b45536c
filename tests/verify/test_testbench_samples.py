"""`generate --testbench --samples N` once wrote fewer vectors than asked (a 20000-sample
recording with --samples 50000 gave 20000 and exit 0), so a CI job checked less than it
said. Through the command line: more samples than the data hold is refused in one line with
the limit (exit 2, nothing written); without --samples the bench takes 2000 or all there are;
exactly the limit is accepted."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np

from codegen.cli.generate import main as generate
from tests.cli.helpers import in_process

ROWS = 300


def run(cwd: Path, *argv: str) -> subprocess.CompletedProcess:
    return in_process(list(argv), cwd, generate)


def write_recording(path: Path) -> None:
    """ROWS samples at the default 2 kHz inside the default ranges."""
    t = np.arange(ROWS) / 2000.0
    x = 0.1 + 0.02 * np.sin(2 * np.pi * t)
    rows = [f"{a:.17g},{b:.17g},5e6,8e6" for a, b in zip(t, x, strict=True)]
    path.write_text("t,x,p_r,p_l\n" + "\n".join(rows) + "\n")


def vector_count(path: Path) -> int:
    found = re.search(r"_vector_inputs\[(\d+)\]", path.read_text())
    assert found, path
    return int(found.group(1))


def test_more_samples_than_the_data_hold_is_refused(tmp_path):
    write_recording(tmp_path / "r.csv")
    for target, limit, why in [
            ("float64", ROWS - 1, " (a float test bench also needs the sample after its last)"),
            ("q31", ROWS, "")]:
        result = run(tmp_path, "--target", target, "--testbench", "--recording", "r.csv",
                     "--samples", "50000", "--out", "o")
        assert result.returncode == 2
        assert result.stderr.splitlines() == [
            f"generate: error: --samples 50000: --recording r.csv holds {ROWS} samples; "
            f"allowed: 2 to {limit}{why}"]
        assert not (tmp_path / "o").exists()
    scenario = run(tmp_path, "--target", "q31", "--testbench", "--samples", "50000",
                   "--out", "o")
    assert scenario.returncode == 2 and scenario.stderr.splitlines() == [
        "generate: error: --samples 50000: --scenario trapezoid holds 40000 samples; "
        "allowed: 2 to 40000"]


def test_the_limit_and_the_default_give_the_vectors_they_say(tmp_path):
    write_recording(tmp_path / "r.csv")
    exact = run(tmp_path, "--target", "q31", "--estimator", "sta", "--testbench",
                "--recording", "r.csv", "--samples", str(ROWS), "--out", "o")
    assert exact.returncode == 0, exact.stderr
    assert vector_count(tmp_path / "o" / "q31" / "sta_observer_vectors.c") == ROWS
    default = run(tmp_path, "--target", "float64", "--estimator", "sta", "--testbench",
                  "--recording", "r.csv", "--out", "d")
    assert default.returncode == 0, default.stderr
    vectors = tmp_path / "d" / "float64" / "sta_observer_vectors.c"
    assert vector_count(vectors) == ROWS - 1
    assert f"--recording r.csv --samples {ROWS - 1}" in vectors.read_text()
