"""Section `speed`: the wall time of `generate`, the compiled estimators through cffi, and the
batched float64 reference."""

from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from codegen.config import Config
from codegen.model.estimators import BUILDERS
from codegen.reference import run_reference
from firmware_sim.runners.harness import build


def name_of(config: Config, estimator: str) -> str:
    return config.sta.name if estimator == "sta" else config.hosm.name


def time_generate(repeats: int, config_path: str | None, target: str = "all") -> float:
    """Wall time of the whole command, interpreter start-up included, as a user sees it."""
    times = []
    options = ["--config", config_path] if config_path else []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as out:
            start = time.perf_counter()
            subprocess.run([sys.executable, "-m", "codegen", "--target", target, "--out", out,
                            *options], check=True, capture_output=True)
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def time_c(config: Config, generated: Path, target: str, estimator: str, inputs: dict,
           repeats: int) -> float:
    lib = build(generated / target, name_of(config, estimator))
    count = len(inputs["x"])
    best = min(lib.run_timed(inputs)[1] for _ in range(repeats))
    return count / best


def time_reference(config, estimator: str, scenario, batch: int, steps: int) -> float:
    inputs = {k: np.repeat(v[:steps, None], batch, axis=1) for k, v in scenario.inputs().items()}
    start = time.perf_counter()
    run_reference(BUILDERS[estimator](config), inputs)
    return steps * batch / (time.perf_counter() - start)
