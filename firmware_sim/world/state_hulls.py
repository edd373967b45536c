"""Each state's extremes on the paper scenarios (float64 reference): the cross-check that
`generate --explain` prints beside the range derived from the envelope, and the rule q31
followed before the envelope, which `smo-codegen bench` compares against."""

from __future__ import annotations

import numpy as np
import sympy as sp

from codegen.config import Config
from codegen.fixed.analysis import DerivedRange, input_intervals
from codegen.fixed.intervals import Interval, bound
from codegen.model.blocks import StepModel
from codegen.program import StepProgram
from codegen.records.counts import in_step_units
from codegen.reference import run_reference
from firmware_sim.world.scenarios import PAPER_SCENARIOS

#: Seconds of each paper scenario simulated for the cross-check of `--explain`.
SIMULATED_SECONDS = 6.0


def simulated_hulls(config: Config, model: StepModel) -> dict[str, Interval]:
    """Each state's extremes over the first seconds of the paper scenarios (float64
    reference): the cross-check that `--explain` prints beside the derived range."""
    runs = [in_step_units(config, make(config, duration=SIMULATED_SECONDS))
            for make in PAPER_SCENARIOS.values()]
    library = {k: np.stack([r.inputs()[k] for r in runs], axis=1) for k in ("x", "p_r", "p_l")}
    history = run_reference(model, library, record_states=True).states
    return {name: Interval(float(np.min(seen)), float(np.max(seen)))
            for name, seen in history.items()}


def simulated_ranges(config: Config, model: StepModel, program: StepProgram
                     ) -> dict[str, DerivedRange]:
    """The rule q31 followed before the envelope: each state's simulated hull, with its
    initial value over the declared inputs and 0, widened by `q31.margin` of its magnitude.
    Kept for `smo-codegen bench`, which prints what the soundness of the derived ranges
    costs against it."""
    hulls = simulated_hulls(config, model)
    inputs = {sp.Symbol(n, real=True): i for n, i in input_intervals(config, program).items()}
    initial = dict(program.init.results)
    ranges = {}
    for state in program.states:
        hull = hulls[state.name].hull(bound(initial[state.name], inputs)).hull(Interval(0, 0))
        margin = config.q31.margin * max(hull.magnitude, 1e-9)
        ranges[state.name] = DerivedRange(Interval(hull.low - margin, hull.high + margin),
                                          f"simulation + {config.q31.margin:.0%}")
    return ranges
