"""Instructions per step on the emulated cores over windows of several scenarios, not only
the one window `smo-codegen bench` measures (the trapezoid's first 0.2 s): the cost depends
on the data (the square root's unit steps, the friction machine's branches), so a goal must
hold on motion, holds, hard stops and reversals alike, and for the worst single step, not
only on average. Each window restarts the estimator (init at its first sample) and runs 200
steps. `python -m codegen.bench.cost_windows [CORES [TARGETS]]`, e.g. `m0,m4 q31,float32`."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from codegen.config import load_config
from codegen.pipeline import generate
from codegen.records.scenario import Scenario
from firmware_sim.runners import bare_metal as bm
from firmware_sim.runners import cortex_m as cm
from firmware_sim.runners.harness import build
from firmware_sim.world import standstill_scenarios as standstill
from firmware_sim.world.scenarios import PAPER_SCENARIOS

WINDOW = 200  # samples, one step each
WINDOWS_PER_SCENARIO = 3


def scenarios() -> dict[str, Scenario]:
    """The paper's two over 20 s, and three of ours with holds, hard stops and reversals."""
    config = load_config(None)
    return {"trapezoid": PAPER_SCENARIOS["trapezoid"](config, duration=20.0),
            "saw": PAPER_SCENARIOS["saw"](config, duration=20.0),
            "press": standstill.press_scenario(config),
            "hard stops": standstill.hard_stop_scenario(config),
            "short and long strokes": standstill.short_long_scenario(config)}


def per_step(generated: Path, target: str, name: str, core: str,
             chosen: dict[str, Scenario], seed: int = 5) -> list[tuple[str, int, np.ndarray]]:
    """(scenario, first sample, instructions of each step) of each window."""
    lib = build(generated / target, name)
    rng = np.random.default_rng(seed)
    rows = []
    for scenario_name, scenario in chosen.items():
        inputs = scenario.inputs()
        count = len(inputs["x"])
        for start in sorted(int(s) for s in rng.integers(0, count - WINDOW,
                                                         WINDOWS_PER_SCENARIO)):
            window = {k: v[start:start + WINDOW] for k, v in inputs.items()}
            if target == "q31":
                window = lib.quantize(window)
            firmware = cm.build_firmware(generated / target, lib, core, window, WINDOW, False)
            rows.append((scenario_name, start,
                         bm.instructions_between_calls(firmware, f"{name}_step")))
    return rows


def main(argv: list[str]) -> int:
    cores = (argv[0] if argv else "m0,m4").split(",")
    targets = (argv[1] if len(argv) > 1 else "q31,float32").split(",")
    chosen = scenarios()
    with tempfile.TemporaryDirectory() as scratch:
        generated = Path(scratch)
        generate(load_config(None), generated, targets)
        print("| target | estimator | core | windows | mean of a window (min to max) "
              "| worst single step (where) |")
        print("|---|---|---|---|---|---|")
        for core in cores:
            for target in targets:
                for name in ("sta_observer", "hosm_observer"):
                    rows = per_step(generated, target, name, core, chosen)
                    means = [float(np.mean(steps)) for _, _, steps in rows]
                    worst = max(rows, key=lambda row: int(row[2].max()))
                    step = int(np.argmax(worst[2]))
                    print(f"| {target} | {name} | {core} | {len(rows)} | {min(means):.0f} to "
                          f"{max(means):.0f} | {int(worst[2].max())} ({worst[0]}, sample "
                          f"{worst[1] + step}) |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
