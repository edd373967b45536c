"""Section `accuracy`: the reference and the generated C against the simulated truth."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.bench.speed import name_of
from codegen.config import Config
from codegen.model.estimators import BUILDERS
from codegen.reference import run_reference
from codegen.verify.metrics import error_metrics
from firmware_sim.runners.harness import build
from firmware_sim.world.scenarios import PAPER_SCENARIOS


def accuracy(config: Config, generated: Path) -> dict:
    table = {}
    for scenario_name, make in PAPER_SCENARIOS.items():
        scenario = make(config, duration=20.0)
        truth = scenario.truth["F"]
        peak = float(np.max(np.abs(truth)))
        for estimator in BUILDERS:
            ref = run_reference(BUILDERS[estimator](config), scenario.inputs()).outputs
            runs = {"reference": {k: v[:, 0] for k, v in ref.items()}}
            for target in ("float64", "float32", "q31"):
                lib = build(generated / target, name_of(config, estimator))
                if target == "q31":
                    runs[target] = lib.to_float(lib.run(lib.quantize(scenario.inputs())))
                else:
                    runs[target] = lib.run(scenario.inputs())
            still = scenario.truth["v"] == 0.0
            moving = np.abs(scenario.truth["v"]) > 0.02
            for run, outputs in runs.items():
                force = outputs["force"]
                metrics = error_metrics(force, truth)
                metrics["velocity_rms"] = error_metrics(outputs["velocity"],
                                                        scenario.truth["v"])["rms"]
                metrics["rms_percent_of_peak"] = 100 * metrics["rms"] / peak
                metrics["rms_at_standstill"] = error_metrics(force[still], truth[still])["rms"]
                metrics["rms_moving_over_2cm_s"] = error_metrics(force[moving],
                                                                 truth[moving])["rms"]
                table[f"{estimator}/{scenario_name}/{run}"] = metrics
        table[f"peak_load/{scenario_name}"] = peak
    return table
