"""Recordings and duty cycles as people have them (issue 25, class 9): a semicolon CSV with
decimal commas, tab-separated cells, units in the header, an unused text column are read
exactly as the plain file; a cell like `4_680_252`, a trailing comma, a unit other than the
SI one, a header in no accepted dialect are refused through the real command line with one
line naming the row and the column, or what was found and what is expected (exit 2, no
traceback, every file as before)."""

from __future__ import annotations

import numpy as np
import pytest

from codegen.config import load_config
from codegen.records.duty_cycle import load_duty_cycle
from codegen.records.recording import load_csv
from tests.cli.helpers import in_process, one_line_refusal, recording_text, tree

ROWS = 100
RNG = np.random.default_rng(25)
#: Full-precision values, so that a decimal comma read wrongly cannot go unnoticed.
T = np.arange(ROWS) / 2000.0
VALUES = {"t": T, "x": 0.1 + 0.01 * RNG.random(ROWS), "p_r": 8e6 + 1e5 * RNG.random(ROWS),
          "p_l": 7e6 + 1e5 * RNG.random(ROWS), "F": 2e4 * RNG.random(ROWS),
          "v": RNG.standard_normal(ROWS), "a": RNG.standard_normal(ROWS),
          "f": 100.0 * RNG.standard_normal(ROWS)}
UNITS = {"t": "s", "x": "m", "p_r": "Pa", "p_l": "Pa", "F": "N", "v": "m/s", "a": "m/s^2",
         "f": "N"}


def table(header: list[str], delimiter: str = ",", comma: bool = False,
          extra: dict[str, list[str]] | None = None, end: str = "") -> str:
    """The recording's columns under `header` (a name, or a name and its unit), then the
    `extra` text columns, each row ended by `end`."""
    names = [h.split(" ")[0].split("[")[0] for h in header]
    extra = extra or {}
    lines = [delimiter.join([*header, *extra]) + end]
    for k in range(ROWS):
        cells = [repr(float(VALUES[n][k])) for n in names]
        if comma:
            cells = [c.replace(".", ",") for c in cells]
        lines.append(delimiter.join([*cells, *(column[k] for column in extra.values())]) + end)
    return "\n".join(lines) + "\n"


PLAIN = ["t", "x", "p_r", "p_l", "F", "v", "a", "f"]
WITH_UNITS = [f"{n} [{UNITS[n]}]" for n in PLAIN]
NOTES = {"note": [f'"valve {k}, open"' if k % 7 else "" for k in range(ROWS)]}
ACCEPTED = {
    "semicolons and decimal commas": table(PLAIN, ";", comma=True),
    "tabs": table(PLAIN, "\t"),
    "tabs and decimal commas": table(PLAIN, "\t", comma=True),
    "units in brackets": table(WITH_UNITS),
    "units in parentheses": table([f"{n} ({UNITS[n]})" for n in PLAIN]),
    "a text column": table(PLAIN, extra=NOTES),
    "all of them": table(WITH_UNITS, ";", comma=True, extra={"operator": ["A. Smith"] * ROWS}),
    "a trailing comma on every line": table(PLAIN, end=","),
}


@pytest.mark.parametrize("case", list(ACCEPTED))
def test_a_recording_as_people_have_it_is_read_as_the_plain_file(tmp_path, case):
    (tmp_path / "plain.csv").write_text(table(PLAIN))
    (tmp_path / "theirs.csv").write_text(ACCEPTED[case])
    plain, theirs = load_csv(tmp_path / "plain.csv"), load_csv(tmp_path / "theirs.csv")
    for name in ("t", "x", "p_r", "p_l"):
        assert np.array_equal(getattr(theirs, name), getattr(plain, name)), name
    assert theirs.truth is not None and plain.truth is not None
    for name in ("F", "v", "a", "f"):
        assert np.array_equal(theirs.truth[name], plain.truth[name]), name


@pytest.mark.parametrize(("name", "data"), [
    ("excel.csv", ("\ufeff" + recording_text()).encode()),  # UTF-8 byte-order mark
    ("unix_time.csv", recording_text(t0=1e9).encode()),  # absolute timestamps
    ("blank_end.csv", recording_text(extra="\n\n").encode()),  # blank lines at the end
    ("crlf.csv", recording_text().replace("\n", "\r\n").encode()),
])
def test_a_recording_as_exported_is_read(tmp_path, name, data):
    (tmp_path / name).write_bytes(data)
    loaded = load_csv(tmp_path / name, fs=2000.0)
    assert len(loaded.t) == 40 and np.all(loaded.x == 0.1), name


def test_simulate_reads_a_semicolon_recording_as_the_plain_one(tmp_path):
    (tmp_path / "plain.csv").write_text(table(PLAIN))
    (tmp_path / "theirs.csv").write_text(ACCEPTED["all of them"])
    out = {}
    for name in ("plain", "theirs"):
        result = in_process(["simulate", "--recording", f"{name}.csv", "--out", name],
                            tmp_path)
        assert result.returncode == 0, result.stderr
        out[name] = (tmp_path / name / "metrics.csv").read_bytes()
    assert out["theirs"] == out["plain"]


def test_a_duty_cycle_as_people_have_it_is_read_as_the_plain_file(tmp_path):
    config = load_config(None)
    t = np.arange(200) / config.fs
    x = 0.1 + 0.05 * np.sin(t)
    force = 1e4 + 1e3 * np.cos(t)
    rows = [tuple(repr(float(v)) for v in r) for r in zip(t, x, force, strict=True)]
    (tmp_path / "plain.csv").write_text("t,x,F\n" + "".join(",".join(r) + "\n" for r in rows))
    (tmp_path / "theirs.csv").write_text(
        "t [s];x [m];F [N];comment\n"
        + "".join(";".join(c.replace(".", ",") for c in r) + ";ok\n" for r in rows))
    plain = load_duty_cycle(tmp_path / "plain.csv", config)
    theirs = load_duty_cycle(tmp_path / "theirs.csv", config)
    at = np.linspace(0.0, plain.duration, 1001)
    for a, b in zip(plain.evaluate(at), theirs.evaluate(at), strict=True):
        assert np.array_equal(a, b)
    assert np.array_equal(plain.load(at), theirs.load(at))


def _with(text: str, row: int, cell: int, value: str) -> str:
    """`text` with the cell `cell` of line `row` (1 is the header) replaced."""
    lines = text.split("\n")
    cells = lines[row - 1].split(",")
    cells[cell] = value
    lines[row - 1] = ",".join(cells)
    return "\n".join(lines)


def _ended(text: str, row: int, end: str) -> str:
    """`text` with line `row` (1 is the header) ended by `end`."""
    lines = text.split("\n")
    lines[row - 1] += end
    return "\n".join(lines)


BASE = table(["t", "x", "p_r", "p_l"])
REFUSED = {
    "a cell with digit group separators": (
        _with(BASE, 7, 2, "4_680_252"),
        "r.csv: row 7, column p_r: '4_680_252' is not a number (digit group separators are "
        "not read: write 4680252); allowed: a decimal number such as 1.5e6 or -0.25"),
    "a trailing comma on one row": (
        _ended(BASE, 9, ","),
        "r.csv: row 9 has 5 cells, the header has 4: cell 5, after column 'p_l', is '' (a "
        "trailing ','?); allowed: one cell per column of the header"),
    "decimal commas between commas": (
        BASE.replace(BASE.split("\n")[1], "0,0,0,1,8000000,5,7000000,5"),
        "r.csv: row 2 has 8 cells, the header has 4: cell 5, after column 'p_l', is "
        "'8000000' (decimal commas? with ',' between cells they split numbers: separate the "
        "cells by ';' or a tab); allowed: one cell per column of the header"),
    "a pressure in bar": (
        BASE.replace("p_r", "p_r [bar]", 1),
        "r.csv: column 'p_r [bar]' is in bar, but p_r is read in Pa; allowed: 'p_r' or "
        "'p_r [Pa]' (convert the column to SI units)"),
    "spaces between cells": (
        BASE.replace(",", " "),
        "r.csv: missing column(s) t, x, p_r, p_l; the header holds 't x p_r p_l' (',' "
        "between cells); needed: t, x, p_r, p_l (and optionally F, v, a, f), separated by "
        "',', ';' or a tab"),
    "a capital T": (
        BASE.replace("t", "T", 1),
        "r.csv: column 'T' is not one of t, x, p_r, p_l, F, v, a, f; did you mean 't'? "
        "(column names are case-sensitive)"),
}


@pytest.mark.parametrize("command", ["simulate", "tune"])
@pytest.mark.parametrize("case", list(REFUSED))
def test_a_recording_not_read_is_refused_in_one_line(tmp_path, case, command):
    text, expected = REFUSED[case]
    (tmp_path / "r.csv").write_text(text)
    before = tree(tmp_path)
    args = [command, "--recording", "r.csv", *(["--out", "s"] if command == "simulate" else
                                               ["--write", "w.toml"])]
    line = one_line_refusal(in_process(args, tmp_path))
    assert line == f"smo-codegen {command}: error: {expected}", line
    assert tree(tmp_path) == before


def test_a_duty_cycle_not_read_is_refused_in_one_line(tmp_path):
    lines = ["t,x,F", *(f"{k / 2000!r},0.1,1000.0" for k in range(200))]
    lines[5] = "0.002,0.1,4_680_252"
    (tmp_path / "d.csv").write_text("\n".join(lines) + "\n")
    before = tree(tmp_path)
    line = one_line_refusal(in_process(["simulate", "--duty-cycle", "d.csv", "--out", "s"],
                                       tmp_path))
    assert line == ("smo-codegen simulate: error: duty cycle d.csv: row 6, column F: "
                    "'4_680_252' is not a number (digit group separators are not read: write "
                    "4680252); allowed: a decimal number such as 1.5e6 or -0.25"), line
    assert tree(tmp_path) == before
