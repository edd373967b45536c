"""Where HOSM's low-pass should sit, from a recording (`smo-codegen tune`, issue 14 item 5).

Eq. (29) filters the whole estimate u - f - m z3, so the measured hydraulic force u, the
load's fast part, lags through G; hosm.filter = "inertia" filters m z3 alone and passes u
as measured, noise included; a pressure low-pass H on u trades the two. With the truth
column F, each placement is run (the float64 reference) and its RMS error measured. Without
it, the error each one adds through u is predicted from u itself: the pressure noise sigma
from u's high-frequency content (the second difference, whose variance is 6 sigma^2 for
white noise, by its median absolute deviation so that the load's own edges do not count),
and a filter H's lag as the part of u that 1 - H removes beyond the noise:
error(H)^2 = RMS((1 - H) u)^2 - sigma^2 |1 - H|^2 + sigma^2 |H|^2 (|.|^2: the sum of the
squared impulse response), with H = G for "estimate" and H = 1 for "inertia".
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
from scipy.signal import lfilter

from codegen.config import Config
from codegen.model.butterworth import butterworth
from codegen.model.estimators import hosm_estimator
from codegen.model.lowpass_filter import discretise
from codegen.records.scenario import Scenario
from codegen.reference import run_reference

#: Cut-offs of the pressure low-pass (order 2) that tune and the bench try, rad/s.
PRESSURE_CUTOFFS = (100.0, 300.0, 1000.0, 3000.0)
#: The order of that low-pass.
PRESSURE_ORDER = 2
#: Impulse responses are summed over this many samples for the noise gains.
_IMPULSE = 1 << 14


def placements(config: Config) -> dict[str, Config]:
    """The configurations compared: eq. (29), "inertia", and "inertia" with the pressure
    low-pass at each of PRESSURE_CUTOFFS (the friction as configured)."""
    hosm = config.hosm
    chosen = {"estimate": replace(config, hosm=replace(hosm, filter="estimate",
                                                       pressure_filter_order=0,
                                                       pressure_cutoff=None)),
              "inertia": replace(config, hosm=replace(hosm, filter="inertia",
                                                      pressure_filter_order=0,
                                                      pressure_cutoff=None))}
    for cutoff in PRESSURE_CUTOFFS:
        if cutoff < np.pi * config.fs:
            chosen[f"inertia+pressure_{cutoff:g}"] = replace(config, hosm=replace(
                hosm, filter="inertia", pressure_filter_order=PRESSURE_ORDER,
                pressure_cutoff=cutoff))
    return chosen


def pressure_noise(u: np.ndarray) -> float:
    """sigma of the white noise on u, from its second difference (N)."""
    second = np.diff(u, 2)
    mad = float(np.median(np.abs(second - np.median(second))))
    return 1.4826 * mad / np.sqrt(6.0)


def _filters(config: Config) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
    """(b, a) of what each placement puts u through (None-free: "inertia" is b = a = [1])."""
    chosen: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
        "estimate": discretise(config.filter, config.Ts), "inertia": ((1.0,), (1.0,))}
    for name, varied in placements(config).items():
        if varied.hosm.pressure_filter_order:
            design = butterworth(PRESSURE_ORDER, float(varied.hosm.pressure_cutoff), config.Ts,
                                 config.filter.discretisation)
            chosen[name] = (design.b, design.a)
    return chosen


def predicted(config: Config, recording: Scenario) -> dict[str, Any]:
    """Without the truth: the noise estimate and each placement's predicted error through u."""
    plant = config.plant
    u = plant.A * (recording.p_r - plant.n * recording.p_l)
    sigma = pressure_noise(u)
    impulse = np.zeros(_IMPULSE)
    impulse[0] = 1.0
    errors = {}
    for name, (b, a) in _filters(config).items():
        h = lfilter(b, a, impulse)
        rest = impulse - h
        removed = float(np.mean((u - lfilter(b, a, u)) ** 2))
        lag = max(removed - sigma**2 * float(np.sum(rest**2)), 0.0)
        errors[name] = float(np.sqrt(lag + sigma**2 * float(np.sum(h**2))))
    best = min(errors, key=errors.__getitem__)
    return {"pressure_noise_N": sigma, "predicted_rms_N": errors, "expected_best": best,
            "why": _why(errors, sigma, best)}


def _why(errors: dict[str, float], sigma: float, best: str) -> str:
    lag = errors["estimate"]
    if best == "estimate":
        return (f"u's noise ({sigma:.3g} N) exceeds what eq. (29)'s lag costs ({lag:.3g} N): "
                "filtering the whole estimate wins")
    if best == "inertia":
        return (f"eq. (29)'s lag on u costs about {lag:.3g} N, u's own noise only "
                f"{sigma:.3g} N: leave u as measured")
    return (f"u's noise ({sigma:.3g} N) and eq. (29)'s lag ({lag:.3g} N) are both worth "
            f"trading: {best} predicts {errors[best]:.3g} N")


def measured(config: Config, recording: Scenario) -> dict[str, Any]:
    """With the truth column F: each placement's RMS error of F_hat - F."""
    errors = {}
    for name, varied in placements(config).items():
        force = run_reference(hosm_estimator(varied), recording.inputs()).outputs["force"]
        errors[name] = float(np.sqrt(np.mean((force[:, 0] - recording.truth["F"]) ** 2)))
    best = min(errors, key=errors.__getitem__)
    return {"rms_N": errors, "best": best}


def placement_report(config: Config, recording: Scenario) -> dict[str, Any]:
    """What tune prints about HOSM's filter placement for this recording: the prediction
    from u always, the measured errors too when the recording has the load."""
    report: dict[str, Any] = {"prediction": predicted(config, recording)}
    if recording.truth is not None and "F" in recording.truth:
        report["measured"] = measured(config, recording)
    return report
