"""A Butterworth low-pass for the estimate, its cut-off placed relative to the chattering
frequency, in the same form as eq. (23) and discretised as the generator will."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, freqs

from codegen.config import FilterConfig
from codegen.errors import UserError
from codegen.model.lowpass_filter import check_dc_gain, discretise


@dataclass(frozen=True)
class LowpassDesign:
    """G(s) = numerator / denominator (highest power first) and its discrete b, a."""

    order: int
    cutoff: float  # rad/s
    numerator: tuple[float, ...]
    denominator: tuple[float, ...]
    b: tuple[float, ...]
    a: tuple[float, ...]
    method: str


def butterworth(order: int, cutoff: float, Ts: float, method: str) -> LowpassDesign:
    """scipy's analog Butterworth of `order` at `cutoff` rad/s (unit DC gain), discretised by
    `method` ("tustin" or "zoh") at Ts. A cut-off at or above the Nyquist frequency, or one
    so low that the discretised filter loses its DC gain, is refused (UserError)."""
    nyquist = np.pi / Ts
    if not cutoff < nyquist:
        raise UserError(f"the designed low-pass cut-off tune.cutoff_ratio * w_c = {cutoff:.4g} "
                        f"rad/s is not below the Nyquist frequency pi fs = {nyquist:.4g} rad/s; "
                        "allowed: a smaller tune.cutoff_ratio or actuator.K_omega")
    num, den = butter(order, cutoff, btype="low", analog=True)
    numerator = tuple(float(c) for c in np.trim_zeros(num, "f"))
    denominator = tuple(float(c) for c in den)
    designed = FilterConfig(numerator, denominator, method)
    check_dc_gain(designed, Ts, "float64")
    b, a = discretise(designed, Ts)
    return LowpassDesign(order, cutoff, numerator, denominator, b, a, method)


def gain_at(numerator: tuple[float, ...], denominator: tuple[float, ...], omega: float) -> float:
    """|G(j omega)|: how much of the chattering at omega the filter lets through."""
    _, response = freqs(numerator, denominator, worN=[omega])
    return float(abs(response[0]))
