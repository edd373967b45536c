"""Bench section `press_design`: the design `tune --duty-cycle` writes for a machine of our own,
per stroke-sensor grade, judged on a duty cycle it never saw.

The machine is examples/press/machine.toml (80 kg, 1 kHz) fitted with a B-bit stroke sensor
over its 0.5 m stroke with matching noise (firmware_sim.world.sensors). For each grade the
design search of `tune` (codegen.design.search) runs on the press's working cycle
(duty_cycle.toml); the configuration read (the paper's semantics) and the tuned design are
then scored on the second job (duty_cycle_b.toml), in float64 (the reference) and in q31
(the generated code, compiled): RMS of F_hat - F,
its share of the peak load, holding and moving RMS and the maximum, after the first second.

`tune_wall_time` times the real command on the 58.8 s cycle at 1 kHz, as a user runs it.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from codegen.config import Config, config_from_dict
from codegen.design.score import force_score
from codegen.design.search import applied, search
from codegen.model.estimators import hosm_estimator, sta_estimator
from codegen.pipeline import generate
from codegen.records.duty_cycle import load_duty_cycle
from codegen.records.scenario import Scenario
from codegen.reference import run_reference
from firmware_sim.runners.harness import build
from firmware_sim.world.plant import simulate_duty_cycle
from firmware_sim.world.sensors import GRADES, stroke_grade

PRESS = Path(__file__).resolve().parents[2] / "examples" / "press"
MACHINE, TUNED_ON, JUDGED_ON = (PRESS / "machine.toml", PRESS / "duty_cycle.toml",
                                PRESS / "duty_cycle_b.toml")
BUILDERS = {"sta": sta_estimator, "hosm": hosm_estimator}
#: The goals of issue 21: both estimators within this share of the peak load (RMS) from 12
#: to 16 bits, q31 within 1 % + 1 N of float64, and tune's wall time on two cores.
GOAL_PERCENT_OF_PEAK = 0.5
GOAL_TUNE_SECONDS = 60.0


def _forces(config: Config, estimator: str, data: Scenario) -> dict[str, np.ndarray]:
    """The estimator's force on the data: the float64 reference, and the q31 code that
    `generate` writes, compiled (bit-exact to the integer model, and much faster)."""
    model = BUILDERS[estimator](config)
    name = config.sta.name if estimator == "sta" else config.hosm.name
    with tempfile.TemporaryDirectory() as work:
        generate(config, Path(work), ["q31"], estimator)
        lib = build(Path(work) / "q31", name)
        q31 = lib.to_float(lib.run(lib.quantize(data.inputs())))["force"]
    return {"float64": run_reference(model, data.inputs()).outputs["force"][:, 0],
            "q31": q31}


def graded_raw(bits: int) -> dict[str, Any]:
    """The press's configuration as written, with a `bits`-bit stroke sensor."""
    raw = tomllib.loads(MACHINE.read_text(encoding="utf-8"))
    base = config_from_dict(raw, str(MACHINE))
    sensor = stroke_grade(base, bits)
    raw["sensors"] = {**raw.get("sensors", {}), "x_resolution": sensor.x_resolution,
                      "x_noise": sensor.x_noise}
    return raw


def grade_figures(bits: int) -> dict[str, Any]:
    """One grade: the search's choices and its seconds, and per design, estimator and
    target the figures on the unseen job."""
    raw = graded_raw(bits)
    read = config_from_dict(raw, f"{MACHINE} with {bits} bits")
    start = time.perf_counter()
    outcome = search(raw, read, simulate_duty_cycle(read, load_duty_cycle(TUNED_ON, read)),
                     list(BUILDERS))
    seconds = time.perf_counter() - start
    tuned = config_from_dict(applied(raw, outcome.keys), read.source)
    table: dict[str, Any] = {"search_seconds": seconds, "chosen": dict(outcome.choices),
                             "notes": list(outcome.notes)}
    # the same machine and sensors under both designs: one response to the second job
    judged = simulate_duty_cycle(read, load_duty_cycle(JUDGED_ON, read))
    for design, config in (("paper", read), ("tuned", tuned)):
        for estimator in BUILDERS:
            forces = _forces(config, estimator, judged)
            for target, force in forces.items():
                score = force_score(force, judged)
                table[f"{design}/{estimator}/{target}"] = {
                    **score.as_dict(), "percent_of_peak": score.percent_of_peak}
            f64, q31 = (table[f"{design}/{estimator}/{t}"]["rms"] for t in ("float64", "q31"))
            table[f"{design}/{estimator}/q31_within_1pc_1N"] = bool(q31 <= 1.01 * f64 + 1.0)
    for estimator in BUILDERS:
        share = table[f"tuned/{estimator}/float64"]["percent_of_peak"]
        table[f"tuned/{estimator}/goal_{GOAL_PERCENT_OF_PEAK:g}pc_met"] = bool(
            share is not None and share <= GOAL_PERCENT_OF_PEAK)
    return table


def tune_wall_time() -> dict[str, Any]:
    """`smo-codegen tune --duty-cycle` on the press's working cycle, as a user runs it."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "codegen.cli.smo_codegen", "tune", "--config",
                    str(MACHINE), "--duty-cycle", str(TUNED_ON)], check=True,
                   capture_output=True)
    seconds = time.perf_counter() - start
    return {"seconds": seconds, "goal": f"at most {GOAL_TUNE_SECONDS:g}",
            "met": bool(seconds <= GOAL_TUNE_SECONDS)}


def press_design(grades: tuple[int, ...] = GRADES) -> dict[str, Any]:
    """The section: tune's wall time, then each grade's figures."""
    return {"tune_wall_time": tune_wall_time(),
            **{f"{bits}bit": grade_figures(bits) for bits in grades}}
