"""The data a check runs on: a CSV recording at the configuration's rate, the simulated
response of the machine to a duty cycle, or a simulated scenario (the paper's two at 20 s, or
one of the envelope scenarios at its own length)."""

from __future__ import annotations

import numpy as np

from codegen.config import Config
from codegen.errors import UserError
from codegen.records.duty_cycle import load_duty_cycle
from codegen.records.recording import declared_ranges, load_csv
from codegen.records.scenario import Scenario
from codegen.targets.c_common import INPUT_UNITS
from firmware_sim.world.envelope_scenarios import ENVELOPE_SCENARIOS
from firmware_sim.world.plant import simulate_duty_cycle
from firmware_sim.world.scenarios import PAPER_SCENARIOS

SCENARIOS = (*PAPER_SCENARIOS, *ENVELOPE_SCENARIOS)
PAPER_DURATION = 20.0  # s


def recording(config: Config, csv: str | None, scenario: str,
              duty: str | None = None) -> Scenario:
    """The CSV when given (its rate must be sampling.fs), else the machine's response to the
    duty cycle `duty` when given, else the named scenario."""
    if csv is not None:
        return load_csv(csv, fs=config.fs, ranges=declared_ranges(config))
    if duty is not None:
        return duty_cycle(config, duty)
    return built_in(config, scenario)


def duty_cycle(config: Config, path: str) -> Scenario:
    """The configuration's plant, friction and sensors driven through the duty cycle in
    `path`, with the exact truth; refused, as a built-in scenario is, when the sensed inputs
    leave the declared ranges (the pressures follow from the plant, not from the file)."""
    data = simulate_duty_cycle(config, load_duty_cycle(path, config))
    problem = outside_ranges(config, data)
    if problem is not None:
        raise UserError(f"--duty-cycle {path}: the machine's simulated response: {problem}; "
                        "declare ranges that hold it in the configuration's [ranges]")
    return data


def built_in(config: Config, name: str, duration: float | None = None) -> Scenario:
    """A built-in scenario (at its own length unless `duration` is given), refused when an
    input leaves the declared ranges: the generated code clamps every such sample, so a
    check on it would pass while testing nothing."""
    if name in PAPER_SCENARIOS:
        data = PAPER_SCENARIOS[name](config, duration=duration or PAPER_DURATION)
    else:
        case = ENVELOPE_SCENARIOS[name]
        data = case.make(config, duration or case.duration)
    problem = outside_ranges(config, data)
    if problem is not None:
        raise UserError(f"--scenario {name}: {problem}; declare ranges that hold it in the "
                        "configuration's [ranges], or use --recording with your own data")
    return data


def outside_ranges(config: Config, data: Scenario) -> str | None:
    """The first input of `data` (x, p_r, p_l) that leaves its declared range, said with its
    span and the range; None when all stay inside."""
    for name, values in data.inputs().items():
        low, high = getattr(config.ranges, name)
        span = (float(np.min(values)), float(np.max(values)))
        if span[0] < low or span[1] > high:
            unit = INPUT_UNITS[name][0]
            return (f"its input {name} spans [{span[0]:.6g}, {span[1]:.6g}] {unit}, outside "
                    f"the declared ranges.{name} = [{low:g}, {high:g}] {unit}")
    return None
