"""Error statistics of an estimate against the truth: what docs/ and tests report."""

from __future__ import annotations

import numpy as np


def error_metrics(estimate: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """RMS, bias (mean), max |.| and 99th percentile |.| of estimate - truth."""
    error = np.asarray(estimate, dtype=np.float64) - np.asarray(truth, dtype=np.float64)
    return {
        "rms": float(np.sqrt(np.mean(error**2))),
        "bias": float(np.mean(error)),
        "max": float(np.max(np.abs(error))),
        "p99": float(np.percentile(np.abs(error), 99)),
    }
