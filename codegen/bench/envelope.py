"""Section `envelope`: q31 on the envelope scenarios of each plant."""

from __future__ import annotations

from codegen.bench.envelope_check import VARIANTS, run_envelope
from firmware_sim.world.envelope_scenarios import PLANTS


def envelope() -> dict:
    """Per estimator and plant, on every envelope scenario (codegen/bench/envelope_check.py):
    RMS of F_hat - F of the float64 reference and of the q31 integer model, their ratio and
    the samples with STATE_SATURATED; per state, the largest ratio over the scenarios of the
    float64 hull's magnitude to the q31 range's (1: the range is all used; 1/2^k: k bits of
    precision spent on soundness; above 1: the range does not hold the hull) and where."""
    table = {}
    for variant in VARIANTS:
        for plant in PLANTS:
            results = run_envelope(plant, variant)
            for r in results:
                table[f"{variant}/{plant}/{r.scenario}"] = {
                    "rms_float64": r.rms_float64, "rms_q31": r.rms_q31,
                    "ratio": r.rms_q31 / r.rms_float64, "saturated_samples": r.saturated,
                    "samples": r.samples}
            for state in results[0].derived:
                widest = max(results, key=lambda r, s=state: r.hull_ratio[s])
                table[f"{variant}/{plant}/hull_over_range/{state}"] = {
                    "ratio": widest.hull_ratio[state], "scenario": widest.scenario}
    return table
