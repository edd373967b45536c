"""A sampled record: time, the three measured inputs and, when known, the exact truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.io_contract import INPUT_NAMES, TRUTH_NAMES

#: The truth columns of a simulated scenario or a recording that has them.
TRUTH_COLUMNS = TRUTH_NAMES
#: The measured inputs every estimator takes.
INPUT_COLUMNS = INPUT_NAMES


@dataclass(frozen=True)
class Scenario:
    """A sampled record: time, the three measured inputs and, when known, the truth."""

    name: str
    t: np.ndarray
    x: np.ndarray
    p_r: np.ndarray
    p_l: np.ndarray
    truth: dict[str, np.ndarray] | None = None

    @property
    def fs(self) -> float:
        return 1.0 / float(self.t[1] - self.t[0])

    def inputs(self) -> dict[str, np.ndarray]:
        return {"x": self.x, "p_r": self.p_r, "p_l": self.p_l}
