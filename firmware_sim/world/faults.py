"""Sensor faults, as options of a scenario: what a stroke or pressure sensor does when it
fails. Each fault changes the measured inputs only; the truth stays what the cylinder did.

    faulty = apply_faults(scenario, [StuckSensor("x", 4.0, 4.5), Spike("p_r", (6.0,), 3e7)])
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from codegen.records.scenario import INPUT_COLUMNS, Scenario


def _window(t: np.ndarray, start: float, end: float) -> np.ndarray:
    return (t >= start) & (t < end)


def _check_signal(signal: str) -> None:
    if signal not in INPUT_COLUMNS:
        raise ValueError(f"signal {signal!r}: allowed {', '.join(INPUT_COLUMNS)}")


@dataclass(frozen=True)
class StuckSensor:
    """The sensor repeats the value it read at `start` until `end`."""

    signal: str
    start: float
    end: float

    def apply(self, t: np.ndarray, inputs: dict[str, np.ndarray]) -> None:
        _check_signal(self.signal)
        held = _window(t, self.start, self.end)
        if held.any():
            inputs[self.signal][held] = inputs[self.signal][np.argmax(held)]


@dataclass(frozen=True)
class Dropout:
    """Every sensor repeats its last value from `start` to `end` (a stalled bus)."""

    start: float
    end: float

    def apply(self, t: np.ndarray, inputs: dict[str, np.ndarray]) -> None:
        for signal in INPUT_COLUMNS:
            StuckSensor(signal, self.start, self.end).apply(t, inputs)


@dataclass(frozen=True)
class Spike:
    """Single-sample outliers: `amplitude` added at the samples nearest to `times`."""

    signal: str
    times: tuple[float, ...]
    amplitude: float

    def apply(self, t: np.ndarray, inputs: dict[str, np.ndarray]) -> None:
        _check_signal(self.signal)
        for moment in self.times:
            inputs[self.signal][int(np.argmin(np.abs(t - moment)))] += self.amplitude


@dataclass(frozen=True)
class Saturation:
    """The sensor reads its full scale from `start` to `end` (an open wire, say)."""

    signal: str
    start: float
    end: float
    full_scale: float

    def apply(self, t: np.ndarray, inputs: dict[str, np.ndarray]) -> None:
        _check_signal(self.signal)
        inputs[self.signal][_window(t, self.start, self.end)] = self.full_scale


@dataclass(frozen=True)
class StepJump:
    """From `start` on, the sensor reads `offset` more than the truth (a slipped encoder)."""

    signal: str
    start: float
    offset: float

    def apply(self, t: np.ndarray, inputs: dict[str, np.ndarray]) -> None:
        _check_signal(self.signal)
        inputs[self.signal][t >= self.start] += self.offset


@dataclass(frozen=True)
class NotANumber:
    """The sensor delivers NaN from `start` to `end` (a failed conversion)."""

    signal: str
    start: float
    end: float

    def apply(self, t: np.ndarray, inputs: dict[str, np.ndarray]) -> None:
        _check_signal(self.signal)
        inputs[self.signal][_window(t, self.start, self.end)] = np.nan


Fault = StuckSensor | Dropout | Spike | Saturation | StepJump | NotANumber


def apply_faults(scenario: Scenario, faults: list[Fault]) -> Scenario:
    """A copy of the scenario whose measured inputs suffer the faults, in the given order."""
    inputs = {k: v.copy() for k, v in scenario.inputs().items()}
    for fault in faults:
        fault.apply(scenario.t, inputs)
    names = ", ".join(type(f).__name__ for f in faults)
    return dataclasses.replace(scenario, name=f"{scenario.name} with {names}", **inputs)


#: The faults docs/robustness.md lists, on the 10 s trapezoid scenario: name: (faults, when
#: it is over).
CATALOGUE: dict[str, tuple[list[Fault], float]] = {
    "stuck stroke": ([StuckSensor("x", 4.0, 4.5)], 4.5),
    "stroke spikes": ([Spike("x", (3.0, 3.3), 0.5)], 3.3),
    "pressure spike": ([Spike("p_r", (5.0,), 3.0e7)], 5.0),
    "pressure at full scale": ([Saturation("p_l", 4.0, 4.5, 25.0e6)], 4.5),
    "stroke jump": ([StepJump("x", 4.0, 0.005)], 4.0),
    "dropout": ([Dropout(4.0, 4.5)], 4.5),
    "NaN pressure": ([NotANumber("p_r", 4.0, 4.05)], 4.05),
}
#: The estimate is back when it stays within this many newtons of the fault-free estimate.
BACK_WITHIN = 20.0


def recovery_time(t: np.ndarray, estimate: np.ndarray, fault_free: np.ndarray,
                  over: float) -> float:
    """Seconds from the end of a fault until the estimate stays within BACK_WITHIN of the
    fault-free estimate for the rest of the run (0 if it never leaves after the end)."""
    off = np.nonzero((np.abs(estimate - fault_free) > BACK_WITHIN) & (t >= over))[0]
    return float(t[off[-1]] - over) if len(off) else 0.0
