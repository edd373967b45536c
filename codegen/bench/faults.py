"""Section `faults`: each sensor fault of the catalogue, its status bits and recovery."""

from __future__ import annotations

import numpy as np

from codegen.config import Config
from codegen.model.estimators import BUILDERS
from codegen.reference import run_reference
from firmware_sim.world.faults import CATALOGUE, apply_faults, recovery_time
from firmware_sim.world.scenarios import PAPER_SCENARIOS


def faults(config: Config) -> dict:
    """Per estimator and fault of the catalogue (10 s trapezoid, float64 reference): the
    status bits seen, the largest |F_hat| and the recovery time (firmware_sim/world/faults.py)."""
    clean = PAPER_SCENARIOS["trapezoid"](config, duration=10.0)
    table = {}
    for estimator, make in BUILDERS.items():
        model = make(config)
        fault_free = run_reference(model, clean.inputs()).outputs["force"][:, 0]
        for name, (catalogue_faults, over) in CATALOGUE.items():
            result = run_reference(model, apply_faults(clean, catalogue_faults).inputs())
            force = result.outputs["force"][:, 0]
            table[f"{estimator}/{name}"] = {
                "status_bits_seen": int(np.bitwise_or.reduce(result.status[:, 0])),
                "max_abs_force": float(np.max(np.abs(force))),
                "recovery_s": recovery_time(clean.t, force, fault_free, over)}
    return table
