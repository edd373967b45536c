"""One row of a verification: how one field of one estimator compares with its reference."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The closed-loop acceptance rule, the one definition that verify, bench and the tests read:
#: a target's RMS error against the true load may be RMS_FACTOR times the float64
#: reference's plus RMS_ALLOWANCE newtons.
RMS_FACTOR = 1.01
RMS_ALLOWANCE = 1.0  # N


def rms_limit(reference_rms: float) -> float:
    """The largest RMS error a target may have where the float64 reference has this one."""
    return RMS_FACTOR * reference_rms + RMS_ALLOWANCE


def within_reference(rms: float, reference_rms: float) -> bool:
    """Whether a target's RMS error meets the acceptance rule (a NaN does not)."""
    return rms <= rms_limit(reference_rms)


@dataclass(frozen=True)
class Row:
    """A field's comparison. `first` is the first failing sample (index into the recording),
    None when every sample passes; `limit` says what was allowed, in words."""

    estimator: str
    field: str
    unit: str
    max_diff: float
    rms_diff: float
    first: int | None
    first_time: float | None
    samples: int
    limit: str

    @property
    def passed(self) -> bool:
        return self.first is None


def compare(estimator: str, field: str, unit: str, actual: np.ndarray, expected: np.ndarray,
            allowed: np.ndarray | float, index: np.ndarray, t: np.ndarray, limit: str) -> Row:
    """|actual - expected| against `allowed` on every sample; `index` maps the compared
    samples to rows of the recording, whose times are `t`."""
    diff = np.abs(np.asarray(actual, dtype=np.float64) - np.asarray(expected, dtype=np.float64))
    bad = ~(diff <= allowed)  # a NaN difference fails
    first = int(index[np.argmax(bad)]) if bad.any() else None
    finite = diff[np.isfinite(diff)]
    return Row(estimator, field, unit,
               float(np.max(diff)) if diff.size else 0.0,
               float(np.sqrt(np.mean(finite**2))) if finite.size else 0.0,
               first, float(t[first]) if first is not None else None, int(diff.size), limit)


def accuracy_row(estimator: str, estimate: np.ndarray, reference: np.ndarray,
                 truth: np.ndarray, t: np.ndarray) -> Row:
    """Closed loop against the recording's true load: the C's RMS error may exceed the float64
    reference's by 1 % + 1 N. On failure `first` is the sample of the largest error."""
    error = np.abs(estimate - truth)
    err_c = float(np.sqrt(np.mean(error**2)))
    err_ref = float(np.sqrt(np.mean((reference - truth) ** 2)))
    worst = None if within_reference(err_c, err_ref) else int(np.argmax(error))
    return Row(estimator, "force - true load (closed loop)", "N", float(np.max(error)), err_c,
               worst, None if worst is None else float(t[worst]), len(truth),
               f"RMS <= {RMS_FACTOR:g} x float64 reference's {err_ref:.4g} N "
               f"+ {RMS_ALLOWANCE:g} N")
