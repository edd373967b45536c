"""The data a check runs on: a CSV recording at the configuration's rate, or a simulated
scenario (the paper's two at 20 s, or one of the envelope scenarios at its own length)."""

from __future__ import annotations

from codegen.config import Config
from firmware_sim.envelope_scenarios import ENVELOPE_SCENARIOS
from firmware_sim.recording import load_csv
from firmware_sim.scenarios import PAPER_SCENARIOS, Scenario

SCENARIOS = (*PAPER_SCENARIOS, *ENVELOPE_SCENARIOS)
PAPER_DURATION = 20.0  # s


def recording(config: Config, csv: str | None, scenario: str) -> Scenario:
    """The CSV when given (its rate must be sampling.fs), else the named scenario."""
    if csv is not None:
        return load_csv(csv, fs=config.fs)
    if scenario in PAPER_SCENARIOS:
        return PAPER_SCENARIOS[scenario](config, duration=PAPER_DURATION)
    case = ENVELOPE_SCENARIOS[scenario]
    return case.make(config, case.duration)
