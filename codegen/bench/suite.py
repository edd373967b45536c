"""`smo-codegen bench`'s sections in the order of its report: `measure` runs them all,
`variants` the variants of issue 14 alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.bench.accuracy import accuracy
from codegen.bench.cores import cortex_m, riscv
from codegen.bench.envelope import envelope
from codegen.bench.equivalence import equivalence
from codegen.bench.faults import faults
from codegen.bench.goals import GOALS
from codegen.bench.press_design import press_design
from codegen.bench.q31 import error_budget, q31_figures, q31_formats
from codegen.bench.speed import time_c, time_generate, time_reference
from codegen.bench.variants_check import (
    hosm_filter,
    press_example,
    standstill,
    standstill_sensors,
    standstill_unseen,
    variants_q31,
)
from codegen.config import Config
from codegen.model.estimators import BUILDERS
from firmware_sim.runners.harness import build
from firmware_sim.world.scenarios import PAPER_SCENARIOS


def measure(config: Config, config_path: str | None, generated: Path, quick: bool) -> dict:
    repeats = 1 if quick else 3
    scenario = PAPER_SCENARIOS["trapezoid"](config, duration=20.0)
    long_inputs = {k: np.tile(v, 25) for k, v in scenario.inputs().items()}  # 1e6 samples
    speed = {"generate_all_s": time_generate(repeats, config_path),
             "generate_q31_s": time_generate(repeats, config_path, "q31")}
    for target in ("float64", "float32"):
        for estimator in BUILDERS:
            speed[f"{target}_{estimator}_samples_per_s"] = time_c(
                config, generated, target, estimator, long_inputs, repeats)
    for estimator in BUILDERS:
        speed[f"reference_{estimator}_sample_steps_per_s_batch256"] = time_reference(
            config, estimator, scenario, batch=256, steps=2000)
    speed["reference_sample_steps_per_s_batch256"] = min(
        speed[f"reference_{e}_sample_steps_per_s_batch256"] for e in BUILDERS)
    q31 = q31_figures(config, generated, scenario)
    speed.update({k: v for k, v in q31.items() if k.endswith("per_s_batch256")})
    speed["integer_model_sample_steps_per_s_batch256"] = min(
        speed[f"integer_model_{e}_sample_steps_per_s_batch256"] for e in BUILDERS)
    lib = build(generated / "q31", config.sta.name)
    speed["q31_sta_samples_per_s"] = len(long_inputs["x"]) / min(
        lib.run_timed(lib.quantize(long_inputs))[1] for _ in range(repeats))
    goals = {}
    for key, (goal, sense) in GOALS.items():
        value = speed[key]
        met = value <= goal if sense == "at most" else value >= goal
        goals[key] = {"goal": f"{sense} {goal:g}", "measured": value, "met": bool(met)}
    report = {"speed": speed, "goals": goals,
              "q31_operations_per_step": {k: v for k, v in q31.items()
                                          if k.endswith("operations_per_step")}}
    if not quick:
        report["accuracy"] = accuracy(config, generated)
        report["equivalence"] = equivalence(config, generated)
        report["q31_error_budget"] = error_budget(config)
        report["q31_formats"] = q31_formats(config)
        report["faults"] = faults(config)
        report["cortex_m"] = cortex_m(config, generated)
        report["riscv"] = riscv(config, generated)
        report["envelope"] = envelope()
        report |= variants(config)
        report["press_design"] = press_design()
    return report


def variants(config: Config) -> dict:
    """The sections of the variants of issue 14 (codegen/bench/variants_check.py); the
    sensor grades on examples/press, whatever the configuration."""
    return {"standstill": standstill(config), "standstill_unseen": standstill_unseen(config),
            "standstill_sensors": standstill_sensors(*press_example()),
            "hosm_filter": hosm_filter(config), "variants_q31": variants_q31(config)}
