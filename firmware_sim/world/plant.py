"""A duty cycle run on the configured machine: the plant's response with exact truth.

The motion and load are the duty cycle's; the true friction is the configured law driven by
the true velocity on a grid ten times finer than the sampling; the hydraulic force is
u = m a + f + F (eq. 1), split into chamber pressures around the bias that centres them in
their declared ranges; the configuration's [sensors] add their noise and quantisation.
"""

from __future__ import annotations

from codegen.config import Config
from codegen.records.duty_cycle import DutyCycle
from codegen.records.scenario import Scenario
from firmware_sim.world.scenarios import simulate

#: The seed of a duty cycle's sensor noise unless the caller picks one.
DUTY_CYCLE_SEED = 21


def simulate_duty_cycle(config: Config, duty: DutyCycle, seed: int = DUTY_CYCLE_SEED
                        ) -> Scenario:
    """The recording the configured machine's sensors would make of the duty cycle."""
    duration = (int(duty.duration * config.fs) + 1) * config.Ts
    return simulate(config, duty.name, duty, duty.load, duration, seed, bias_pressure=None)
