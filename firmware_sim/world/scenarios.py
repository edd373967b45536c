"""Simulated experiments with exact ground truth, after the paper's two experiments.

The motion is prescribed (minimum-jerk moves with standstills between them, so velocity
reverses and rests), and so is the load F. The true friction is the model driven by the true
velocity on a grid `oversample` times finer than the sampling. The hydraulic force is
u = m a + f + F (eq. 1), split into the two chamber pressures around a bias pressure, and
stroke and pressures get seeded Gaussian noise and ADC quantisation, as the configuration's
[sensors] declare them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from codegen.config import Config, SensorConfig
from codegen.errors import UserError
from codegen.model.friction import FrictionLaw, PaperFriction
from codegen.records.scenario import Scenario
from firmware_sim.world.truth import true_friction


@dataclass(frozen=True)
class MoveAndHold:
    """Minimum-jerk moves between positions, each followed by a standstill, repeated."""

    positions: tuple[float, ...]
    move_time: float
    hold_time: float

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times t (exact, analytic)."""
        segment = self.move_time + self.hold_time
        n = len(self.positions)
        index = np.floor(t / segment).astype(int)
        start = np.asarray(self.positions)[index % n]
        end = np.asarray(self.positions)[(index + 1) % n]
        tau = np.clip((t - index * segment) / self.move_time, 0.0, 1.0)
        distance = end - start
        shape = tau**3 * (10 - 15 * tau + 6 * tau**2)
        slope = 30 * tau**2 * (1 - tau) ** 2
        curve = 60 * tau * (1 - 3 * tau + 2 * tau**2)
        return (start + distance * shape, distance * slope / self.move_time,
                distance * curve / self.move_time**2)


def ringing(t: np.ndarray, events: np.ndarray, amplitude: np.ndarray, frequency: float,
            decay: float) -> np.ndarray:
    """Damped oscillations started at each event time (transient ringing after a corner)."""
    out = np.zeros_like(t)
    for t0, amp in zip(events, amplitude, strict=True):
        after = t >= t0
        dt = t[after] - t0
        out[after] += amp * np.exp(-dt / decay) * np.sin(2 * np.pi * frequency * dt)
    return out


def trapezoid_load(t: np.ndarray, peak: float = 3000.0, frequency: float = 0.4,
                   overdrive: float = 1.8) -> np.ndarray:
    """A sinusoidal counteraction that saturates into a trapezoid, ringing at each corner."""
    phase = 2 * np.pi * frequency * t
    base = peak * np.clip(overdrive * np.sin(phase), -1.0, 1.0)
    corner = np.arcsin(1.0 / overdrive)
    period = 1.0 / frequency
    starts = np.array([corner, np.pi - corner, np.pi + corner, 2 * np.pi - corner])
    signs = np.array([-1.0, 1.0, 1.0, -1.0])  # the slope's change at each corner
    cycles = np.arange(int(t[-1] / period) + 1)
    events = (starts[None, :] / (2 * np.pi) + cycles[:, None]) * period
    amps = np.broadcast_to(signs, events.shape) * 0.08 * peak
    return base + ringing(t, events.ravel(), amps.ravel(), frequency=18.0, decay=0.06)


def saw_load(t: np.ndarray, peak: float = 4000.0, frequency: float = 2.0,
             fall_time: float = 0.04) -> np.ndarray:
    """A saw counteraction: a slow linear rise to a steep peak, then a fast smooth fall."""
    period = 1.0 / frequency
    rise_time = period - fall_time
    phase = np.mod(t, period)
    rising = -0.4 + 1.4 * phase / rise_time
    fall = np.clip((phase - rise_time) / fall_time, 0.0, 1.0)
    falling = 1.0 - 1.4 * 0.5 * (1 - np.cos(np.pi * fall))
    return peak * np.where(phase < rise_time, rising, falling)


#: How many RMS pressure errors the simulated pressures keep from the ends of their ranges.
PRESSURE_MARGIN = 6.0


def centred_bias(config: Config, u: np.ndarray) -> float:
    """The bias pressure that keeps both chamber pressures of the hydraulic force u (p_r =
    n b + u / 2A, p_l = b - u / 2An) inside their declared ranges, in the middle of what
    allows it; a UserError when no bias does."""
    A, n = config.plant.A, config.plant.n
    margin = PRESSURE_MARGIN * config.sensors.p_error
    (r_low, r_high), (l_low, l_high) = config.ranges.p_r, config.ranges.p_l
    u_low, u_high = float(np.min(u)), float(np.max(u))
    low = max((r_low + margin - u_low / (2 * A)) / n, l_low + margin + u_high / (2 * A * n))
    high = min((r_high - margin - u_high / (2 * A)) / n, l_high - margin + u_low / (2 * A * n))
    if low > high:
        raise UserError(f"the hydraulic force u = m a + f + F of this motion and load, "
                        f"{u_low:.6g} to {u_high:.6g} N, needs chamber pressures beyond "
                        f"ranges.p_r = [{r_low:g}, {r_high:g}] and ranges.p_l = [{l_low:g}, "
                        f"{l_high:g}] Pa at A = {A:g} m^2, n = {n:g}; allowed: a load within "
                        "what the declared pressures can push")
    return 0.5 * (low + high)


def simulate(config: Config, name: str, motion: MoveAndHold, load: Callable, duration: float,
             seed: int = 0, sensors: SensorConfig | None = None, oversample: int = 10,
             bias_pressure: float | None = 8.0e6, friction: FrictionLaw | None = None
             ) -> Scenario:
    """Sample a prescribed motion and load as the estimators' sensors would see them (with
    bias_pressure None, the bias that centres the pressures in their declared ranges)."""
    sensors = sensors or config.sensors
    friction = friction or PaperFriction(config.friction)
    n_samples = round(duration * config.fs)
    fine_t = np.arange(n_samples * oversample) * (config.Ts / oversample)
    _, fine_v, _ = motion.evaluate(fine_t)
    fine_f = true_friction(friction, fine_v, config.Ts / oversample)

    t = np.arange(n_samples) * config.Ts
    x, v, a = motion.evaluate(t)
    f = fine_f[::oversample]
    F = load(t)
    plant = config.plant
    u = plant.m * a + f + F
    if bias_pressure is None:
        bias_pressure = centred_bias(config, u)
    p_r = plant.n * bias_pressure + u / (2 * plant.A)
    p_l = bias_pressure - u / (2 * plant.A * plant.n)

    rng = np.random.default_rng(seed)

    def sense(signal: np.ndarray, noise: float, lsb: float) -> np.ndarray:
        return np.round((signal + rng.normal(0.0, noise, signal.shape)) / lsb) * lsb

    return Scenario(
        name=name, t=t,
        x=sense(x, sensors.x_noise, sensors.x_resolution),
        p_r=sense(p_r, sensors.p_noise, sensors.p_resolution),
        p_l=sense(p_l, sensors.p_noise, sensors.p_resolution),
        truth={"F": F, "v": v, "a": a, "f": f},
    )


def trapezoid_scenario(config: Config, duration: float = 20.0, seed: int = 1) -> Scenario:
    """Paper experiment 1: 0.4 Hz sinusoidal counteraction, a trapezoid load with ringing."""
    motion = MoveAndHold(positions=(0.05, 0.15), move_time=0.9, hold_time=0.35)
    return simulate(config, "trapezoid_0.4Hz", motion, trapezoid_load, duration, seed)


def saw_scenario(config: Config, duration: float = 20.0, seed: int = 2,
                 sensors: SensorConfig | None = None) -> Scenario:
    """Paper experiment 2: 2 Hz saw-shaped counteraction with steep load peaks."""
    motion = MoveAndHold(positions=(0.04, 0.16, 0.10), move_time=1.2, hold_time=0.5)
    return simulate(config, "saw_2Hz", motion, saw_load, duration, seed, sensors)


PAPER_SCENARIOS: dict[str, Callable[..., Scenario]] = {
    "trapezoid": trapezoid_scenario,
    "saw": saw_scenario,
}


@lru_cache(maxsize=4)
def st_bench_scenario(config: Config) -> Scenario:
    """The ST targets' test bench scenario (their TESTBENCH_SCENARIO, TESTBENCH_SAMPLES long),
    simulated once a configuration for both estimators and both types."""
    from codegen.targets.st.backend import TESTBENCH_SAMPLES, TESTBENCH_SCENARIO

    return PAPER_SCENARIOS[TESTBENCH_SCENARIO](config, duration=TESTBENCH_SAMPLES / config.fs)
