"""Scenarios to and from CSV: columns t, x, p_r, p_l, and F, v, a, f when the truth is known.

Reading streams the file: lines of bounded length, converted a block of rows at a time by
numpy's C reader (and, only where it refuses a block, once more by the csv module to name the
bad row and cell), so memory follows the samples, not the bytes, and every malformed file
gets one message naming its row and column.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

import numpy as np

from codegen.config import Config
from codegen.errors import UserError
from codegen.output import open_regular
from codegen.records.scenario import INPUT_COLUMNS, TRUTH_COLUMNS, Scenario
from codegen.records.table import Header, check_cells, number, read_header

#: Relative tolerance on the sampling period of a recording, on top of the rounding of the
#: time values themselves (absolute timestamps carry only about 1e-7 s at t = 1e9 s).
PERIOD_TOLERANCE = 1e-6
#: The longest line accepted: a row of eight numbers at full precision needs about 200.
MAX_LINE = 4096
#: Rows converted to numbers at a time.
BLOCK_ROWS = 65536
#: A value beyond its declared range by more than this many times the range's width is
#: refused: no sensor reads that, and the estimators would only clamp it.
RANGE_FACTOR = 10.0


def csv_text(scenario: Scenario) -> str:
    """The scenario as CSV text with full double precision (17 significant digits)."""
    columns = {"t": scenario.t, **scenario.inputs()}
    if scenario.truth is not None:
        columns.update({k: scenario.truth[k] for k in TRUTH_COLUMNS})
    buffer = io.StringIO()
    np.savetxt(buffer, np.column_stack(list(columns.values())), delimiter=",",
               header=",".join(columns), comments="", fmt="%.17g")
    return buffer.getvalue()


def save_csv(scenario: Scenario, path: str | Path) -> None:
    """Write the scenario as csv_text gives it (commands write it through codegen.output)."""
    Path(path).write_text(csv_text(scenario), encoding="ascii")


#: The forces of a recording without a declared ranges.F: the limit of that key's values.
FORCE_LIMIT = (-1e10, 1e10)


def declared_ranges(config: Config) -> dict[str, tuple[float, float]]:
    """The declared envelope of each recording column (load_csv refuses values far outside
    it); the load F and the friction f, unless ranges.F declares them, within FORCE_LIMIT."""
    r = config.ranges
    force = r.F if r.F is not None else FORCE_LIMIT
    return {"x": r.x, "p_r": r.p_r, "p_l": r.p_l, "v": r.v, "a": r.a, "F": force,
            "f": FORCE_LIMIT}


def load_csv(path: str | Path, fs: float | None = None,
             ranges: dict[str, tuple[float, float]] | None = None) -> Scenario:
    """Read a recording; every malformed file gets one message naming row and column.

    With `fs`, the recording must be sampled at that rate (it is reported, not resampled).
    With `ranges` ({column: (low, high)}), a value further outside its range than
    RANGE_FACTOR times the range's width is refused. A UTF-8 byte-order mark and blank
    lines at the end are accepted.
    """
    path = Path(path)
    try:
        with open_regular(path, "recording", encoding="utf-8-sig", newline="") as handle:
            names, values = _read(path, handle)
    except OSError as err:
        raise UserError(f"cannot read recording {path}: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise UserError(f"{path}: not UTF-8 text ({err.reason} at a byte "
                        f"{err.object[err.start:err.start + 1]!r}); save the recording as "
                        "UTF-8 CSV") from None
    if len(values) < 2:
        raise UserError(f"{path}: {len(values)} sample(s); at least 2 are needed")
    column = {name: values[:, i] for i, name in enumerate(names)}
    _check_ranges(path, column, ranges or {})
    _check_time(path, column["t"], fs)
    truth = None
    if all(k in column for k in TRUTH_COLUMNS):
        truth = {k: column[k] for k in TRUTH_COLUMNS}
    return Scenario(path.stem, column["t"], column["x"], column["p_r"], column["p_l"], truth)


def _lines(path: Path, handle: TextIO) -> Iterator[str]:
    """The file's lines, refusing one longer than MAX_LINE before reading more of it."""
    number = 0
    while line := handle.readline(MAX_LINE + 1):
        number += 1
        if "\0" in line:
            raise UserError(f"{path}: line {number} contains a NUL byte; a CSV text file "
                            "is needed")
        if len(line) > MAX_LINE:
            raise UserError(f"{path}: line {number} is longer than {MAX_LINE} characters; "
                            "a recording has one short row of numbers per line")
        yield line


#: The columns of a recording and the SI units they are read in.
UNITS = {"t": "s", "x": "m", "p_r": "Pa", "p_l": "Pa", "F": "N", "v": "m/s", "a": "m/s^2",
         "f": "N"}


def _read(path: Path, handle: TextIO) -> tuple[list[str], np.ndarray]:
    """The columns read (in the order of the array's columns) and their values."""
    lines = _lines(path, handle)
    first = next(lines, None)
    if first is None:
        raise UserError(f"{path}: empty file; a header t,x,p_r,p_l is needed")
    header = read_header(first, str(path), UNITS, ("t", *INPUT_COLUMNS))
    names = list(header.index)
    blocks: list[np.ndarray] = []
    block: list[str] = []
    first_row, blank_at = 2, None
    for line_number, line in enumerate(lines, start=2):
        if not line.strip():
            blank_at = blank_at or line_number
            continue
        if blank_at is not None:
            raise UserError(f"{path}: row {blank_at} is blank inside the recording; "
                            "allowed: blank lines at the end only")
        block.append(line)
        if len(block) == BLOCK_ROWS:
            blocks.append(_numbers(path, header, names, block, first_row))
            first_row += len(block)
            block = []
    if block:
        blocks.append(_numbers(path, header, names, block, first_row))
    return names, (np.concatenate(blocks) if blocks else np.empty((0, len(names))))


def _numbers(path: Path, header: Header, names: list[str], block: list[str],
             first_row: int) -> np.ndarray:
    """A block of lines as float64 rows of the columns read (numpy's C reader), or, where
    numpy refuses it or a line may hold a quote or the wrong number of cells, the same read
    by the csv module and codegen.records.table, which name the first bad row or cell."""
    delimiter, width = header.delimiter, len(header.cells)
    values = None
    if all('"' not in line and line.count(delimiter) == width - 1 for line in block):
        text = [line.replace(",", ".") for line in block] if header.decimal_comma else block
        with contextlib.suppress(ValueError):
            values = np.loadtxt(text, delimiter=delimiter, dtype=np.float64, ndmin=2,
                                usecols=[header.index[n] for n in names], comments=None)
    if values is not None and np.all(np.isfinite(values)):
        return values
    try:
        rows = header.split(block)
    except csv.Error as err:
        raise UserError(f"{path}: rows {first_row} to {first_row + len(block) - 1} are not "
                        f"CSV ({err})") from None
    out = np.empty((len(rows), len(names)))
    for r, row in enumerate(rows):
        check_cells(header, row, str(path), first_row + r)
        for c, name in enumerate(names):
            out[r, c] = number(header, row[header.index[name]], str(path), first_row + r, name)
    return out


def _check_ranges(path: Path, column: dict[str, np.ndarray],
                  ranges: dict[str, tuple[float, float]]) -> None:
    for name, (low, high) in ranges.items():
        if name not in column:
            continue
        slack = RANGE_FACTOR * (high - low)
        outside = (column[name] < low - slack) | (column[name] > high + slack)
        if np.any(outside):
            row = int(np.argmax(outside))
            raise UserError(f"{path}: row {row + 2}, column {name}: {column[name][row]:g} is "
                            f"more than {RANGE_FACTOR:g} times the width of its declared "
                            f"range [{low:g}, {high:g}] outside it; check the recording's "
                            "units or the configuration's [ranges]")


def _check_time(path: Path, t: np.ndarray, fs: float | None) -> None:
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 3
        raise UserError(f"{path}: the time column is not increasing at row {row}; allowed: "
                        "strictly increasing, evenly spaced times")
    # each time value carries the rounding of its magnitude; a difference of two, twice that
    rounding = 2.0 * math.ulp(float(np.max(np.abs(t)))) + sys.float_info.min
    typical = float(np.median(steps))
    irregular = np.abs(steps - typical) > PERIOD_TOLERANCE * typical + 2.0 * rounding
    if np.any(irregular):
        row = int(np.argmax(irregular)) + 3
        raise UserError(f"{path}: the time column is irregular at row {row} (step "
                        f"{steps[row - 3]:.6g} s, the median step is {typical:.6g} s); "
                        "allowed: evenly spaced samples")
    span = float(t[-1] - t[0])
    period = span / len(steps)  # rounding of the ends spread over the whole span
    if fs is not None and abs(period * fs - 1.0) > PERIOD_TOLERANCE + rounding / span:
        raise UserError(f"{path}: sampled at {1 / period:.6g} Hz but the configuration's "
                        f"sampling.fs is {fs:g} Hz; resample the recording or set sampling.fs")
