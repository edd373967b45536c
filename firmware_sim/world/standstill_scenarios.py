"""Scenarios of our own for the load at standstill (issue 14): a press-like duty cycle, long
holds with the load changing during the hold, holds after short and after long strokes, hard
stops from 0.8 m/s, and slow creeping motion at a given speed, each with exact ground truth
(`simulate`).

`segments` splits a run into the parts the standstill figures are about: holding (the true
velocity is 0), moving (it is not) and reversing (the first `REVERSAL_WINDOW` seconds of a
motion against the direction of the one before, where presliding friction is at work), and
the holds again by the time since the stop (`HOLD_START`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from codegen.config import Config, SensorConfig
from codegen.records.scenario import Scenario
from firmware_sim.world.scenarios import MoveAndHold, simulate

#: How long after a reversal a sample counts as "reversing", s.
REVERSAL_WINDOW = 0.15
#: The holds are also split at these times after the stop, s: the start of a hold, where the
#: velocity estimate still lags the stop, and the rest.
HOLD_START = (0.05, 0.2)


@dataclass(frozen=True)
class Workload:
    """How heavy a machine's work is: the scenarios' loads are scaled by `load_scale`, and
    the chamber pressures sit around `bias_pressure` (Pa), high enough that the rod side stays
    positive at the peak load."""

    load_scale: float = 1.0
    bias_pressure: float = 8.0e6


#: The paper's rig (loads to 4.5 kN), what the scenarios were built for.
PAPER_RIG = Workload()
#: examples/press/machine.toml's 80 kg press: the press's loads from 7.8 to 35 kN, the rod
#: side at 4 MPa at the peak (63/36 mm, 12.5 MPa bias).
HEAVY_PRESS = Workload(load_scale=35.0e3 / 4.5e3, bias_pressure=12.5e6)


@dataclass(frozen=True)
class Creep:
    """Constant-speed creep, alternately up and down: `leg_time` at +speed, then at -speed,
    the velocity changing between them by minimum-jerk ramps of `ramp_time` (from rest at
    t = 0). Position, velocity and acceleration are exact."""

    start: float
    speed: float
    leg_time: float
    ramp_time: float = 0.2

    def _ramps(self, t_end: float) -> tuple[np.ndarray, np.ndarray]:
        """Start times of the velocity ramps and each one's velocity change."""
        period = self.leg_time + self.ramp_time
        count = int(t_end / period) + 2
        starts = np.arange(count) * period
        changes = np.where(np.arange(count) % 2 == 1, -2.0, 2.0) * self.speed
        changes[0] = self.speed
        return starts, changes

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        starts, changes = self._ramps(float(t[-1]) + self.ramp_time)
        x = np.full(t.shape, self.start)
        v, a = np.zeros(t.shape), np.zeros(t.shape)
        T = self.ramp_time
        for t0, dv in zip(starts, changes, strict=True):
            tau = np.clip((t - t0) / T, 0.0, 1.0)
            after = np.maximum(t - t0 - T, 0.0)
            x += dv * (T * (2.5 * tau**4 - 3 * tau**5 + tau**6) + after)
            v += dv * tau**3 * (10 - 15 * tau + 6 * tau**2)
            a += dv / T * 30 * tau**2 * (1 - tau) ** 2
        return x, v, a


@dataclass(frozen=True)
class HardStops:
    """Moves between `positions` at constant acceleration `accel` up to `speed`, a coast, and
    a constant deceleration to rest (the acceleration jumps at every corner, so the
    differentiator meets a jerk impulse where the piston stops), each followed by a hold of
    `hold_time`, repeated. Position, velocity and acceleration are exact."""

    positions: tuple[float, ...]
    speed: float
    accel: float
    hold_time: float

    def _move(self, distance: float) -> tuple[float, float, float]:
        """Peak speed, ramp time and coast time of a move over |distance|."""
        peak = min(self.speed, math.sqrt(abs(distance) * self.accel))
        ramp = peak / self.accel
        return peak, ramp, abs(distance) / peak - ramp

    @property
    def move_time(self) -> float:
        """The longest move's duration (what a caller's segments are sized by)."""
        steps = np.diff(np.r_[self.positions, self.positions[0]])
        return max(2 * ramp + coast for ramp, coast in
                   (self._move(float(d))[1:] for d in steps))

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, v, a = np.empty(t.shape), np.zeros(t.shape), np.zeros(t.shape)
        start, here = 0.0, self.positions[0]
        x.fill(here)
        index = 0
        while start <= float(t[-1]):
            there = self.positions[(index + 1) % len(self.positions)]
            sign = 1.0 if there >= here else -1.0
            peak, ramp, coast = self._move(there - here)
            tau = t - start
            up = (tau >= 0) & (tau < ramp)
            cruise = (tau >= ramp) & (tau < ramp + coast)
            down = (tau >= ramp + coast) & (tau < 2 * ramp + coast)
            after = tau >= 2 * ramp + coast
            late = tau - ramp - coast
            a[up], a[down] = sign * self.accel, -sign * self.accel
            v[up] = sign * self.accel * tau[up]
            v[cruise] = sign * peak
            v[down] = sign * (peak - self.accel * late[down])
            x[up] = here + sign * 0.5 * self.accel * tau[up] ** 2
            x[cruise] = here + sign * (0.5 * peak * ramp + peak * (tau[cruise] - ramp))
            x[down] = here + sign * (0.5 * peak * ramp + peak * coast + peak * late[down]
                                     - 0.5 * self.accel * late[down] ** 2)
            x[after] = there
            v[after], a[after] = 0.0, 0.0
            start += 2 * ramp + coast + self.hold_time
            here, index = there, index + 1
        return x, v, a


def _hold_load(motion: MoveAndHold | HardStops, low: float, high: float
               ) -> Callable[[np.ndarray], np.ndarray]:
    """A load at `low` while moving that rises to `high` and back during each hold (a press
    pressing a part): a raised cosine over the hold, plus a slow ripple of 5 % of the range."""
    period = motion.move_time + motion.hold_time

    def load(t: np.ndarray) -> np.ndarray:
        phase = np.mod(t, period) - motion.move_time
        in_hold = np.clip(phase / motion.hold_time, 0.0, 1.0)
        bump = 0.5 * (1.0 - np.cos(2.0 * np.pi * in_hold))
        ripple = 0.05 * (high - low) * np.sin(2.0 * np.pi * 1.3 * t)
        return low + (high - low) * bump + ripple

    return load


def press_scenario(config: Config, duration: float = 15.0, seed: int = 31,
                   sensors: SensorConfig | None = None, workload: Workload = PAPER_RIG) -> Scenario:
    """A press: 40 mm strokes in 0.4 s and 1.1 s holds (the piston still 73 % of the time),
    the load 1 kN while moving and up to 4.5 kN during each hold (times `workload.load_scale`)."""
    motion = MoveAndHold(positions=(0.08, 0.12), move_time=0.4, hold_time=1.1)
    load = _hold_load(motion, 1000.0 * workload.load_scale, 4500.0 * workload.load_scale)
    return simulate(config, "press", motion, load, duration, seed, sensors,
                    bias_pressure=workload.bias_pressure)


def long_holds_scenario(config: Config, duration: float = 17.0, seed: int = 32,
                        sensors: SensorConfig | None = None, workload: Workload = PAPER_RIG
                        ) -> Scenario:
    """80 mm strokes in 0.8 s, then 4 s holds in which the load swings from 0.5 to 3 kN and
    back (a crane holding a load that is being changed; times `workload.load_scale`)."""
    motion = MoveAndHold(positions=(0.06, 0.14), move_time=0.8, hold_time=4.0)
    load = _hold_load(motion, 500.0 * workload.load_scale, 3000.0 * workload.load_scale)
    return simulate(config, "long_holds_changing", motion, load, duration, seed, sensors,
                    bias_pressure=workload.bias_pressure)


def short_long_scenario(config: Config, duration: float = 16.0, seed: int = 33) -> Scenario:
    """Holds of 1.2 s after strokes of 2 mm and of 100 mm, in both directions: up 2 mm, up
    100 mm, down 2 mm (a reversal after a long stroke), down 100 mm."""
    motion = MoveAndHold(positions=(0.05, 0.052, 0.152, 0.150), move_time=0.4, hold_time=1.2)
    return simulate(config, "short_long_strokes", motion, _hold_load(motion, 800.0, 2500.0),
                    duration, seed)


def hard_stop_scenario(config: Config, duration: float = 12.0, seed: int = 35) -> Scenario:
    """Hard stops from 0.8 m/s: 150 mm strokes up and down at 10 m/s^2 (the declared
    acceleration's bound), then 1.1 s holds with the load rising from 0.6 to 3 kN."""
    motion = HardStops(positions=(0.05, 0.20), speed=0.8, accel=10.0, hold_time=1.1)
    return simulate(config, "hard_stops", motion, _hold_load(motion, 600.0, 3000.0), duration,
                    seed)


def creep_scenario(config: Config, speed: float, duration: float = 8.0, seed: int = 34,
                   sensors: SensorConfig | None = None, workload: Workload = PAPER_RIG) -> Scenario:
    """Creep at `speed` (m/s) up and down in 2 s legs under a slowly varying 1.5 kN load
    (times `workload.load_scale`)."""
    motion = Creep(start=0.1, speed=speed, leg_time=1.8)

    def load(t: np.ndarray) -> np.ndarray:
        return workload.load_scale * (1500.0 + 500.0 * np.sin(2.0 * np.pi * 0.3 * t))

    return simulate(config, f"creep_{speed * 1e3:.3g}mm_s", motion, load, duration, seed,
                    sensors, bias_pressure=workload.bias_pressure)


def segments(scenario: Scenario) -> dict[str, np.ndarray]:
    """Boolean masks of the holding, moving and reversing samples (from the true velocity)."""
    if scenario.truth is None:
        raise ValueError(f"scenario {scenario.name} has no truth to split by")
    v = scenario.truth["v"]
    moving = v != 0.0
    direction = np.sign(v)
    reversing = np.zeros(len(v), dtype=bool)
    previous, since = 0.0, np.inf
    dt = float(scenario.t[1] - scenario.t[0])
    for k, d in enumerate(direction.tolist()):
        if d != 0.0 and d != previous:
            since = 0.0 if previous != 0.0 else np.inf
            previous = d
        reversing[k] = moving[k] and since < REVERSAL_WINDOW
        since += dt
    held = np.zeros(len(v))  # time since the hold began
    for k in range(1, len(v)):
        held[k] = held[k - 1] + dt if not moving[k] else 0.0
    early, late = HOLD_START
    return {"holding": ~moving, "moving": moving, "reversing": reversing,
            f"holding_first_{early * 1e3:g}ms": ~moving & (held < early),
            f"holding_{early * 1e3:g}_{late * 1e3:g}ms": ~moving & (held >= early) & (held < late),
            f"holding_after_{late * 1e3:g}ms": ~moving & (held >= late)}
