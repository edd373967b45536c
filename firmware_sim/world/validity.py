"""Scenarios for the validity bit and the start at equilibrium: a motion beyond what the STA's
L allows, and a press at rest under load from the first sample.

Both are simulated like the paper's experiments (`firmware_sim.world.scenarios.simulate`): exact
truth, the configured friction driven by the true velocity, the [sensors]' noise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from codegen.config import Config
from codegen.records.scenario import Scenario
from firmware_sim.world.scenarios import MoveAndHold, simulate

#: A minimum-jerk move of distance D in time T peaks at this many D / T^2 of acceleration.
MIN_JERK_PEAK = 10.0 / math.sqrt(3.0)
#: ... and at this many D / T of velocity.
MIN_JERK_SPEED = 1.875


@dataclass(frozen=True)
class AfterRest:
    """A motion that starts after `rest` seconds at its first position."""

    motion: MoveAndHold
    rest: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, v, a = self.motion.evaluate(np.maximum(t - self.rest, 0.0))
        resting = t < self.rest
        return x, np.where(resting, 0.0, v), np.where(resting, 0.0, a)


def beyond_l_motion(config: Config, factor: float = 3.0, rest: float = 0.2) -> AfterRest:
    """Moves back and forth whose peak acceleration is `factor` times the STA's L, as long as
    the declared speed allows: the distance D = v_max T / MIN_JERK_SPEED at most, and a
    fifth of the stroke."""
    low, high = config.ranges.x
    accel = factor * config.sta.L
    speed = 0.9 * min(abs(b) for b in config.ranges.v)
    # D = MIN_JERK_PEAK^-1 a T^2 and D <= speed T / MIN_JERK_SPEED give T <= ...
    longest = speed * MIN_JERK_PEAK / (MIN_JERK_SPEED * accel)
    distance = min(0.2 * (high - low), accel * longest**2 / MIN_JERK_PEAK)
    move = math.sqrt(MIN_JERK_PEAK * distance / accel)
    start = low + 0.4 * (high - low)
    return AfterRest(MoveAndHold((start, start + distance), move, 0.3), rest)


def beyond_l_scenario(config: Config, peak_load: float, duration: float = 4.0,
                      seed: int = 23, factor: float = 3.0) -> Scenario:
    """`beyond_l_motion` against a slow sinusoidal load of amplitude `peak_load`."""
    motion = beyond_l_motion(config, factor)

    def load(t: np.ndarray) -> np.ndarray:
        return peak_load * np.sin(2.0 * np.pi * 0.5 * t)

    return simulate(config, f"beyond_L_x{factor:g}", motion, load, duration, seed,
                    bias_pressure=None)


def holding_scenario(config: Config, load: float, duration: float = 0.5,
                     seed: int = 24) -> Scenario:
    """At rest in mid-stroke from the first sample, holding a constant `load`."""
    low, high = config.ranges.x
    middle = 0.5 * (low + high)
    motion = MoveAndHold((middle, middle), 1.0, 1.0)
    return simulate(config, f"holding_{load:g}N", motion, lambda t: np.full_like(t, load),
                    duration, seed, bias_pressure=None)
