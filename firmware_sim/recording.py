"""Scenarios to and from CSV: columns t, x, p_r, p_l, and F, v, a, f when the truth is known."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from codegen.errors import UserError
from firmware_sim.scenarios import INPUT_COLUMNS, TRUTH_COLUMNS, Scenario

#: Relative tolerance on the sampling period of a recording.
PERIOD_TOLERANCE = 1e-6


def save_csv(scenario: Scenario, path: str | Path) -> None:
    """Write the scenario with full double precision (17 significant digits)."""
    columns = {"t": scenario.t, **scenario.inputs()}
    if scenario.truth is not None:
        columns.update({k: scenario.truth[k] for k in TRUTH_COLUMNS})
    table = np.column_stack(list(columns.values()))
    np.savetxt(path, table, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")


def load_csv(path: str | Path, fs: float | None = None) -> Scenario:
    """Read a recording; every malformed file gets one message naming row and column.

    With `fs`, the recording must be sampled at that rate (it is reported, not resampled).
    """
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except OSError as err:
        raise UserError(f"cannot read recording {path}: {err.strerror}") from None
    if not rows:
        raise UserError(f"{path}: empty file; a header t,x,p_r,p_l is needed")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in ("t", *INPUT_COLUMNS) if c not in header]
    if missing:
        raise UserError(f"{path}: missing column(s) {', '.join(missing)}; needed: t, x, p_r, "
                        f"p_l (and optionally {', '.join(TRUTH_COLUMNS)})")
    values = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise UserError(f"{path}: row {r} has {len(row)} cells, the header has {len(header)}")
        for c, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                raise UserError(f"{path}: row {r}, column {header[c]}: {cell!r} is not a "
                                "number") from None
            if not math.isfinite(value):
                raise UserError(f"{path}: row {r}, column {header[c]}: {cell!r} is not finite")
            values[r - 2, c] = value
    if len(values) < 2:
        raise UserError(f"{path}: {len(values)} sample(s); at least 2 are needed")
    column = {name: values[:, i] for i, name in enumerate(header)}
    _check_time(path, column["t"], fs)
    truth = None
    if all(k in column for k in TRUTH_COLUMNS):
        truth = {k: column[k] for k in TRUTH_COLUMNS}
    return Scenario(path.stem, column["t"], column["x"], column["p_r"], column["p_l"], truth)


def _check_time(path: Path, t: np.ndarray, fs: float | None) -> None:
    steps = np.diff(t)
    if np.any(steps <= 0):
        row = int(np.argmax(steps <= 0)) + 3
        raise UserError(f"{path}: the time column is not increasing at row {row}; allowed: "
                        "strictly increasing, evenly spaced times")
    period = float(np.median(steps))
    if np.any(np.abs(steps - period) > PERIOD_TOLERANCE * period + 1e-12):
        row = int(np.argmax(np.abs(steps - period) > PERIOD_TOLERANCE * period + 1e-12)) + 3
        raise UserError(f"{path}: the time column is irregular at row {row} (step "
                        f"{steps[row - 3]:.6g} s, the median step is {period:.6g} s); allowed: "
                        "evenly spaced samples")
    if fs is not None and abs(period * fs - 1.0) > 1e-6:
        raise UserError(f"{path}: sampled at {1 / period:.6g} Hz but the configuration's "
                        f"sampling.fs is {fs:g} Hz; resample the recording or set sampling.fs")
