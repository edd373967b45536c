"""Sections of the q31 target: the cost of the envelope's soundness (`q31_formats`) and the
error budget (`q31_error_budget`)."""

from __future__ import annotations

from codegen.bench.budget import check_budget
from codegen.config import Config
from codegen.fixed.analysis import input_intervals
from codegen.fixed.formats import Rounding
from codegen.fixed.lower_program import lower_program
from codegen.model.estimators import BUILDERS
from codegen.pipeline import fixed_programs
from codegen.program import build_program
from codegen.reference import run_reference
from firmware_sim.world.scenarios import PAPER_SCENARIOS
from firmware_sim.world.state_hulls import simulated_ranges


def q31_formats(config: Config) -> dict:
    """Per estimator, what the soundness of the envelope costs: the format and LSB of the
    velocity, acceleration and force outputs and of every state under the ranges derived
    from the declared envelope, against those the earlier rule (the simulated hull of the
    paper scenarios + q31.margin) would give."""
    rounding = Rounding(config.q31.rounding)
    table = {}
    for estimator, builder in BUILDERS.items():
        model = builder(config)
        program = build_program(model)
        inputs = input_intervals(config, program)
        derived = fixed_programs(config, [program])[0]
        simulated = lower_program(program, rounding, inputs,
                                  simulated_ranges(config, model, program))
        for kind in ("outputs", "states"):
            for new, old in zip(getattr(derived, kind), getattr(simulated, kind), strict=True):
                table[f"{estimator}/{kind[:-1]}/{new.name}"] = {
                    "derived_range": [new.interval.low, new.interval.high],
                    "derived_format": str(new.fmt), "derived_lsb": new.fmt.lsb,
                    "simulated_range": [old.interval.low, old.interval.high],
                    "simulated_format": str(old.fmt), "simulated_lsb": old.fmt.lsb,
                    "bits_given_up": old.fmt.frac_bits - new.fmt.frac_bits}
    return table


def error_budget(config) -> dict:
    """Per estimator and scenario: the share of samples whose decisions agree with float64,
    and per output and state the q31 one-step budget, the largest error seen, their ratio."""
    models = [BUILDERS[e](config) for e in BUILDERS]
    programs = [build_program(m) for m in models]
    fixed = fixed_programs(config, programs)
    table = {}
    for scenario_name, make in PAPER_SCENARIOS.items():
        scenario = make(config, duration=20.0)
        for estimator, program, lowered, model in zip(BUILDERS, programs, fixed, models,
                                                      strict=True):
            ref = run_reference(model, scenario.inputs(), record_states=True)
            check = check_budget(program, lowered, scenario.inputs(), ref)
            key = f"{estimator}/{scenario_name}"
            table[f"{key}/decisions_agree"] = float(check.agree.mean())
            for field, (budget, worst, lsb) in check.fields.items():
                table[f"{key}/{field}"] = {"budget": budget, "max_error": worst, "lsb": lsb,
                                           "ratio": budget / worst if worst else None}
    return table
