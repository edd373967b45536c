"""The preamble's "Regenerate with:" line is the command that regenerates these very files:
it once said `generate --target q31` for files made from `--config heavy.toml`, and so
regenerated the default configuration. Through the command line: the line names the
configuration file as given and the estimator selection when not all, and running it
gives the same bytes; the default configuration's line stays as committed."""

from __future__ import annotations

import shlex
import subprocess
from pathlib import Path

import pytest

from tests.cli.helpers import script_in_process

HEAVY = "[ranges]\nx = [0, 0.3]\n"


def run(cwd: Path, argv: list[str]) -> subprocess.CompletedProcess:
    return script_in_process(argv, cwd)


def regenerate_lines(directory: Path) -> set[str]:
    return {line.split("Regenerate with: ", 1)[1].strip()
            for path in sorted(directory.rglob("*")) if path.is_file()
            for line in path.read_text().splitlines() if "Regenerate with: " in line}


def tree(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes()
            for p in sorted(directory.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("target", ["float64", "q31", "st-real"])
def test_the_line_regenerates_the_files_of_a_configuration_file(tmp_path, target):
    (tmp_path / "conf").mkdir()
    (tmp_path / "conf" / "heavy.toml").write_text(HEAVY)
    made = run(tmp_path, ["generate", "--target", target, "--config", "conf/heavy.toml",
                          "--estimator", "sta", "--out", "o"])
    assert made.returncode == 0, made.stderr
    command = f"generate --target {target} --config conf/heavy.toml --estimator sta"
    assert regenerate_lines(tmp_path / "o") == {command}
    again = run(tmp_path, shlex.split(command))  # into the default ./generated
    assert again.returncode == 0, again.stderr
    assert tree(tmp_path / "generated") == tree(tmp_path / "o")


def test_the_default_configuration_keeps_its_line_and_the_test_bench_names_its_data(tmp_path):
    assert run(tmp_path, ["generate", "--target", "q31", "--out", "d"]).returncode == 0
    assert regenerate_lines(tmp_path / "d") == {"generate --target q31"}
    (tmp_path / "heavy.toml").write_text(HEAVY)
    made = run(tmp_path, ["generate", "--target", "q31", "--testbench", "--config",
                          "heavy.toml", "--samples", "100", "--out", "t"])
    assert made.returncode == 0, made.stderr
    assert regenerate_lines(tmp_path / "t") == {
        "generate --target q31 --config heavy.toml",
        "generate --target q31 --config heavy.toml --testbench --scenario trapezoid "
        "--samples 100"}


def test_a_path_that_would_close_the_comment_is_quoted_and_still_runs(tmp_path):
    """`*/` in the path is split by an empty pair of quotes (codegen/quoting.py), so that no
    comment ends early and the line, split as a shell splits it, gives the same files."""
    (tmp_path / "a*").mkdir()
    (tmp_path / "heavy.toml").write_text(HEAVY)
    made = run(tmp_path, ["generate", "--target", "float64", "--config", "a*/../heavy.toml",
                          "--out", "o"])
    assert made.returncode == 0, made.stderr
    command = "generate --target float64 --config 'a*''/../heavy.toml'"
    assert regenerate_lines(tmp_path / "o") == {command}
    assert shlex.split(command) == ["generate", "--target", "float64", "--config",
                                    "a*/../heavy.toml"]
    assert run(tmp_path, shlex.split(command)).returncode == 0
    assert tree(tmp_path / "generated") == tree(tmp_path / "o")
