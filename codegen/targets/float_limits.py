"""What a floating-point target must resolve of the declared stroke: the estimators work on
e = x - x1_hat, a few micrometres, so a stroke declared far from 0 (x in [6, 6.25] m) leaves
float32 too few steps across it at its end."""

from __future__ import annotations

import numpy as np

from codegen.config import Config
from codegen.errors import UserError
from codegen.model.counts import count_ranges

#: The fewest steps of the number type across the declared stroke at its largest |x|, as a
#: power of 2. Measured (20 s trapezoid shifted by c, float32 C against the truth): HOSM
#: stays within 1 % + 1 N of float64 at c = 1 m (2^21 steps of a 0.25 m stroke) and loses
#: 10 % at c = 6 m (2^19); STA 20 % at c = 100 m (2^15).
STROKE_BITS = 21
_NUMPY_TYPE = {"float64": np.float64, "float32": np.float32}


def check_stroke_resolution(config: Config, number_type: str) -> None:
    """Refuse a declared stroke that `number_type` ("float64" or "float32") cannot resolve
    to 2^STROKE_BITS steps at its end."""
    low, high = count_ranges(config)["x"]  # in counts mode the step's stroke is counts
    top = max(abs(low), abs(high))
    spacing = float(np.spacing(_NUMPY_TYPE[number_type](top)))
    steps = (high - low) / spacing
    if steps < 2.0**STROKE_BITS:
        raise UserError(
            f"ranges.x = [{low:g}, {high:g}] m: {number_type} spaces its numbers "
            f"{spacing:.3g} m apart at {top:g} m, {steps:.3g} steps across the stroke, fewer "
            f"than the 2^{STROKE_BITS} the estimators need; allowed: a stroke measured from a "
            "reference inside or near it (so that the range contains 0 or starts close to "
            "it), or a wider-precision target (float64, q31)")
