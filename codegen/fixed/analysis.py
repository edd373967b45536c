"""Where the q31 formats come from: declared input ranges, and state ranges from simulating
the float64 reference over the scenario library, widened by a stated margin."""

from __future__ import annotations

import numpy as np
import sympy as sp

from codegen.config import Config
from codegen.fixed.intervals import Interval, bound
from codegen.model.blocks import StepModel
from codegen.program import StepProgram
from codegen.reference import run_reference

#: Seconds of each library scenario simulated for the state ranges: at least one period of
#: every motion and load in the library.
SIMULATED_SECONDS = 6.0


def input_intervals(config: Config, program: StepProgram) -> dict[str, Interval]:
    return {name: Interval(*getattr(config.ranges, name)) for name in program.inputs}


def library_inputs(config: Config) -> dict[str, np.ndarray]:
    """The scenario library as one batch of inputs [T, scenarios]."""
    from firmware_sim.scenarios import PAPER_SCENARIOS  # the simulated world, on demand

    runs = [make(config, duration=SIMULATED_SECONDS) for make in PAPER_SCENARIOS.values()]
    return {k: np.stack([r.inputs()[k] for r in runs], axis=1) for k in ("x", "p_r", "p_l")}


def state_intervals(config: Config, model: StepModel, program: StepProgram,
                    library: dict[str, np.ndarray]) -> dict[str, tuple[Interval, str]]:
    """Each state's range: the hull of its simulated values over the scenario library and of
    its initial value over the declared inputs, widened by `q31.margin` of its magnitude."""
    history = run_reference(model, library, record_states=True).states
    inputs = {sp.Symbol(n, real=True): i for n, i in input_intervals(config, program).items()}
    initial = dict(program.init.results)
    result = {}
    for state in program.states:
        seen = history[state.name]
        hull = Interval(float(np.min(seen)), float(np.max(seen)))
        hull = hull.hull(bound(initial[state.name], inputs)).hull(Interval(0.0, 0.0))
        margin = config.q31.margin * max(hull.magnitude, 1e-9)
        result[state.name] = (Interval(hull.low - margin, hull.high + margin),
                              f"simulation + {config.q31.margin:.0%}")
    return result
