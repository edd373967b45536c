"""A built-in scenario whose inputs leave the declared ranges tests nothing: the generated
code clamps every such sample, and simulate and verify once exited 0 (PASS) on them. Through
the command lines: simulate, verify and generate --testbench refuse it in one line naming the
input, the scenario's span, the declared range and what to do (exit 2, nothing written), for
each of x, p_r and p_l; generate --explain's "simulated (paper)" column says "-" then."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.cli.helpers import script_in_process

STROKE = "[ranges]\nx = [0.3, 0.6]\n"  # the built-in scenarios move in about [0.05, 0.15] m


def run_installed(cwd: Path, *argv: str) -> subprocess.CompletedProcess:
    command = shutil.which(argv[0])
    assert command, f"the console script `{argv[0]}` is not installed"
    return subprocess.run([command, *argv[1:]], cwd=cwd, capture_output=True, text=True,
                          check=False)


def run(cwd: Path, *argv: str) -> subprocess.CompletedProcess:
    return script_in_process(list(argv), cwd)


def assert_refused(result: subprocess.CompletedProcess, prefix: str, name: str,
                   declared: str) -> None:
    assert result.returncode == 2, result.stdout + result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith(f"{prefix}: error: --scenario trapezoid: its input {name} "
                               "spans ["), lines[0]
    assert f"outside the declared ranges.{name} = {declared}" in lines[0]
    assert "declare ranges that hold it" in lines[0] and "--recording" in lines[0]


CASES = {  # input: (configuration, declared range as printed, command)
    "x": (STROKE, "[0.3, 0.6] m",
          ["smo-codegen", "simulate", "--scenario", "trapezoid", "--out", "s"]),
    "p_l": ("[ranges]\np_l = [0, 5e6]\n", "[0, 5e+06] Pa",
            ["smo-codegen", "simulate", "--scenario", "trapezoid", "--out", "s"]),
    "p_r": ("[ranges]\np_r = [0, 3e6]\n", "[0, 3e+06] Pa",
            ["generate", "--target", "q31", "--testbench", "--scenario", "trapezoid",
             "--out", "s"]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_scenario_outside_the_declared_ranges_is_refused(tmp_path, name):
    """x through the installed script, p_r and p_l through the same entry points in this
    process (each script start costs seconds of imports)."""
    toml, declared, argv = CASES[name]
    (tmp_path / "c.toml").write_text(toml)
    runner = run_installed if name == "x" else run
    result = runner(tmp_path, *argv, "--config", "c.toml")
    assert_refused(result, " ".join(argv[:2]) if argv[0] == "smo-codegen" else argv[0],
                   name, declared)
    assert not (tmp_path / "s").exists()


def test_verify_refuses_instead_of_passing_on_clamped_inputs(tmp_path):
    (tmp_path / "c.toml").write_text(STROKE)
    assert run(tmp_path, "generate", "--target", "float64", "--config", "c.toml",
               "--out", "g").returncode == 0
    result = run(tmp_path, "smo-codegen", "verify", "--config", "c.toml", "--generated", "g",
                 "--target", "float64", "--scenario", "trapezoid")
    assert_refused(result, "smo-codegen verify", "x", "[0.3, 0.6] m")
    assert "PASS" not in result.stdout


def _simulated_column(text: str) -> list[str]:
    """The "simulated (paper)" cell of every state row of --explain's tables."""
    return [re.split(r"\s{2,}", line.strip())[6]
            for line in text.splitlines() if line.startswith("  state ")]


def test_explain_says_not_simulated_when_the_paper_scenarios_leave_the_ranges(tmp_path):
    (tmp_path / "c.toml").write_text(STROKE)
    result = run(tmp_path, "generate", "--target", "q31", "--estimator", "sta", "--explain",
                 "--config", "c.toml", "--out", "o")
    assert result.returncode == 0, result.stderr
    cells = _simulated_column(result.stdout)
    assert cells and set(cells) == {"-"}, cells
    assert result.stderr.splitlines() == [
        "generate: note: --explain's simulated (paper) column is \"-\": the paper scenario "
        "trapezoid: its input x spans [0.049999, 0.150001] m, outside the declared "
        "ranges.x = [0.3, 0.6] m"]
    default = run(tmp_path, "generate", "--target", "q31", "--estimator", "sta", "--explain",
                  "--out", "d")
    assert default.returncode == 0 and default.stderr == ""
    assert all(cell.startswith("[") for cell in _simulated_column(default.stdout))
