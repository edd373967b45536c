"""Section `equivalence`: how the generated C departs from the float64 reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.bench.speed import name_of
from codegen.config import Config
from codegen.io_contract import OUTPUT_NAMES
from codegen.model.estimators import BUILDERS
from codegen.reference import run_reference
from firmware_sim.runners.harness import build
from firmware_sim.world.scenarios import PAPER_SCENARIOS


def equivalence(config: Config, generated: Path) -> dict:
    """How the generated C departs from the float64 reference on the paper scenarios (20 s):
    float64 closed loop (max |diff| / range per output, and when HOSM first exceeds 1e-9 of
    range), float32 and q31 force spread against float64 (RMS, moving and at standstill), and
    the share of samples where float32 decides sign(e) differently in one step. For STA also:
    the q31 spread without the friction estimate, the share of standstill samples whose
    velocity estimate is exactly 0, and how far float64 moves under x noise of half a q31 LSB."""
    table = {}
    for scenario_name, make in PAPER_SCENARIOS.items():
        scenario = make(config, duration=20.0)
        still = scenario.truth["v"] == 0.0
        for estimator in BUILDERS:
            ref = run_reference(BUILDERS[estimator](config), scenario.inputs(),
                                record_states=True)
            key = f"{estimator}/{scenario_name}"
            name = name_of(config, estimator)
            c64 = build(generated / "float64", name).run(scenario.inputs())
            for field in OUTPUT_NAMES:
                expected = ref.outputs[field][:, 0]
                relative = np.abs(c64[field] - expected) / np.ptp(expected)
                table[f"{key}/float64_max_diff_over_range/{field}"] = float(np.max(relative))
                beyond = np.nonzero(relative > 1e-9)[0]
                table[f"{key}/float64_first_1e-9_excursion_s/{field}"] = (
                    float(scenario.t[beyond[0]]) if len(beyond) else None)
            f64 = ref.outputs["force"][:, 0]
            lib32 = build(generated / "float32", name)
            lib31 = build(generated / "q31", name)
            words31 = lib31.run(lib31.quantize(scenario.inputs()))
            out31 = lib31.to_float(words31)
            spreads = {"float32": lib32.run(scenario.inputs())["force"], "q31": out31["force"]}
            if estimator == "sta":  # F_hat = u - f_hat - m chi_bar: friction enters unfiltered
                without_friction = (out31["force"] + out31["friction"]
                                    - f64 - ref.outputs["friction"][:, 0])
                table[f"{key}/q31_minus_float64_force_without_friction_rms"] = float(
                    np.sqrt(np.mean(without_friction**2)))
                table[f"{key}/exactly_zero_velocity_share_at_standstill"] = {
                    "q31": float(np.mean(words31["velocity"][still] == 0)),
                    "float64": float(np.mean(ref.outputs["velocity"][still, 0] == 0.0))}
                half_lsb = 2.0 ** -(lib31.frac_bits["x"] + 1)
                noisy = dict(scenario.inputs())
                noisy["x"] = noisy["x"] + np.random.default_rng(1).uniform(
                    -half_lsb, half_lsb, len(noisy["x"]))
                moved = run_reference(BUILDERS[estimator](config), noisy).outputs["force"][:, 0]
                table[f"{key}/float64_moved_by_half_q31_lsb_x_noise_rms"] = float(
                    np.sqrt(np.mean((moved - f64) ** 2)))
            for target, force in spreads.items():
                diff = force - f64
                table[f"{key}/{target}_minus_float64_force_rms"] = {
                    "all": float(np.sqrt(np.mean(diff**2))),
                    "moving": float(np.sqrt(np.mean(diff[~still] ** 2))),
                    "standstill": float(np.sqrt(np.mean(diff[still] ** 2))),
                    "p99.9": float(np.percentile(np.abs(diff), 99.9))}
            first = "x1_hat" if estimator == "sta" else "z1_hat"
            e64 = scenario.x - ref.states[first][:, 0]
            e32 = np.float32(scenario.x) - ref.states[first][:, 0].astype(np.float32)
            table[f"{key}/float32_sign_decisions_differing"] = float(
                np.mean(np.sign(e64) != np.sign(e32.astype(np.float64))))
    return table
