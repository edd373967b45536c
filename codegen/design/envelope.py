"""The design that follows from the declared envelope alone, and the configured values that
contradict it: what `tune` writes and warns about before any data exists.

L bounds the highest derivative each differentiator does not estimate: the acceleration for
the STA (eq. 10), the N-th derivative for an HOSM of order N (eq. 24). The envelope gives the
acceleration (ranges.a) and each derivative above it (ranges.derivatives, by default each the
one below over the actuator's time constant mu), so the N-th is the (N-1)-th over mu.
"""

from __future__ import annotations

from codegen.config import Config
from codegen.config.actuator import chattering


def envelope_L(config: Config, estimator: str) -> float:
    """The smallest L that the declared envelope's motion keeps the estimator sliding with."""
    r = config.ranges
    a_max = max(abs(b) for b in r.a)
    if estimator == "sta":
        return a_max
    order = config.hosm.order
    highest = r.derivatives[-1] if order > 3 else a_max
    return highest / chattering(config.actuator).mu


def envelope_warnings(config: Config) -> list[str]:
    """One line per configured L below what the envelope needs, with the cost it implies: a
    differentiator whose L is below the true bound leaves sliding whenever the motion
    exceeds it, and its acceleration estimate then lags by up to the difference."""
    lines = []
    a_max = max(abs(b) for b in config.ranges.a)
    sta_needed = envelope_L(config, "sta")
    if config.sta.k2 < sta_needed:
        cost = config.plant.m * (a_max - config.sta.k2)
        lines.append(f"sta.k2 = {config.sta.k2:.4g} m/s^2 (L = {config.sta.L:.4g}) is below "
                     f"the declared acceleration bound {a_max:.4g} m/s^2 (ranges.a): where "
                     f"the motion exceeds it, the STA stops sliding, and its estimate can lag "
                     f"by up to m (|a| - k2) = {cost:.4g} N; L >= {sta_needed:.4g} follows "
                     "from the envelope")
    hosm_needed = envelope_L(config, "hosm")
    if hosm_needed > config.hosm.L:
        lines.append(f"hosm.L = {config.hosm.L:.4g} m/s^{config.hosm.order} is below the "
                     f"bound {hosm_needed:.4g} of the {config.hosm.order}th derivative of x "
                     "that the envelope implies (ranges.a, ranges.derivatives, mu): where the "
                     "motion exceeds it, the HOSM leaves its sliding set and its acceleration "
                     "estimate lags, by up to m times the acceleration's change over one "
                     "actuator time constant")
    return lines
