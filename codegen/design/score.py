"""How good a force estimate is against the true load: the one definition of the figures that
`simulate`, `tune`, `verify` and the bench report, and of the user's requirement
([accuracy]) against them.

The figures skip the first STARTUP_SECONDS of a run: the estimators start from zero filter
and friction states, and the start-up transient says nothing about the design. Holding is
where the true velocity is exactly 0 (a duty cycle's holds), moving where it is not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.config import AccuracyConfig
from codegen.records.scenario import Scenario

#: The start of a run that the figures leave out, s.
STARTUP_SECONDS = 1.0


@dataclass(frozen=True)
class ForceScore:
    """The force error's figures, N, over the scored samples; `peak` is the true load's."""

    rms: float
    holding: float | None
    moving: float | None
    max: float
    peak: float

    @property
    def percent_of_peak(self) -> float | None:
        return 100.0 * self.rms / self.peak if self.peak > 0.0 else None

    def as_dict(self) -> dict[str, float | None]:
        return {"rms": self.rms, "holding_rms": self.holding, "moving_rms": self.moving,
                "max": self.max, "peak_load": self.peak,
                "rms_percent_of_peak": self.percent_of_peak}

    def text(self) -> str:
        def part(label: str, value: float | None) -> str:
            return f"{label} {value:.4g} N" if value is not None else f"{label} -"

        share = self.percent_of_peak
        percent = f" ({share:.3g} % of the {self.peak:.4g} N peak)" if share is not None else ""
        return (f"RMS {self.rms:.4g} N{percent}, {part('holding', self.holding)}, "
                f"{part('moving', self.moving)}, {part('max', self.max)}")


def scored_samples(data: Scenario) -> np.ndarray:
    """The samples the figures cover: all after STARTUP_SECONDS, or all when the run is not
    longer than twice that."""
    t = data.t - data.t[0]
    keep = t >= STARTUP_SECONDS
    return keep if t[-1] > 2.0 * STARTUP_SECONDS else np.ones(len(t), dtype=bool)


def _rms(error: np.ndarray, mask: np.ndarray) -> np.ndarray | None:
    return np.sqrt(np.mean(error[mask] ** 2, axis=0)) if mask.any() else None


def force_scores(force: np.ndarray, data: Scenario) -> list[ForceScore]:
    """The figures of each column of `force` ([T] or [T, B]) against the data's true load."""
    if data.truth is None or "F" not in data.truth:
        raise ValueError(f"{data.name} has no true load to score against")
    force = np.asarray(force, dtype=np.float64)
    columns = force.reshape(force.shape[0], -1)
    keep = scored_samples(data)
    truth = data.truth["F"]
    error = columns[keep] - truth[keep, None]
    moving = data.truth["v"][keep] != 0.0
    rms = np.sqrt(np.mean(error**2, axis=0))
    holding, moving_rms = _rms(error, ~moving), _rms(error, moving)
    worst = np.max(np.abs(error), axis=0)
    peak = float(np.max(np.abs(truth[keep])))
    return [ForceScore(float(rms[b]), None if holding is None else float(holding[b]),
                       None if moving_rms is None else float(moving_rms[b]), float(worst[b]),
                       peak)
            for b in range(columns.shape[1])]


def force_score(force: np.ndarray, data: Scenario) -> ForceScore:
    """The figures of one estimate ([T])."""
    return force_scores(np.asarray(force).reshape(-1), data)[0]


def unmet(accuracy: AccuracyConfig, score: ForceScore) -> list[str]:
    """The requirements of [accuracy] that the score misses, each in words; [] when it meets
    them all (or requires nothing). A non-finite figure misses every requirement."""
    misses = []
    for key, value in (("force_rms", score.rms), ("force_max", score.max),
                       ("holding_rms", score.holding)):
        required = getattr(accuracy, key)
        if required is None or (value is None and key == "holding_rms"):
            continue
        if not (value is not None and value <= required):
            shown = "not finite" if value is None or not np.isfinite(value) else f"{value:.4g} N"
            misses.append(f"accuracy.{key} = {required:g} N missed: {shown}")
    return misses


def objective(score: ForceScore, accuracy: AccuracyConfig) -> float:
    """The single number tune minimises: the RMS error, and, where [accuracy] requires a
    holding RMS, the larger of the RMS and that figure scaled to the RMS requirement (so a
    design that misses holding does not win on RMS alone). Non-finite scores lose."""
    value = score.rms
    if accuracy.holding_rms is not None and score.holding is not None:
        scale = (accuracy.force_rms or accuracy.holding_rms) / accuracy.holding_rms
        value = max(value, score.holding * scale)
    return value if np.isfinite(value) else float("inf")


def required(accuracy: AccuracyConfig) -> str:
    """The requirements [accuracy] sets, in words ("force_rms <= 175 N, holding_rms <= 175
    N"); "" when it sets none."""
    return ", ".join(f"{key} <= {getattr(accuracy, key):g} N"
                     for key in ("force_rms", "force_max", "holding_rms")
                     if getattr(accuracy, key) is not None)


def verdict(accuracy: AccuracyConfig, misses: list[str]) -> str:
    """unmet()'s result in words, for one line of a report: "meets [accuracy] (force_rms <=
    175 N)", or "misses [accuracy]: " and the missed requirements."""
    if misses:
        return "misses [accuracy]: " + "; ".join(misses)
    return f"meets [accuracy] ({required(accuracy)})"
