"""Sections `cortex_m` and `riscv`: the generated estimators on the emulated cores."""

from __future__ import annotations

from pathlib import Path

from codegen.bench.goals import (
    CORTEX_INSTRUCTION_GOALS,
    CORTEX_RATIO_GOALS,
    CORTEX_SIZE_GOALS,
)
from codegen.bench.speed import name_of
from codegen.config import Config
from codegen.model.estimators import BUILDERS
from firmware_sim.runners.harness import build
from firmware_sim.world.scenarios import PAPER_SCENARIOS


def cortex_m(config: Config, generated: Path) -> dict:
    """Per target, estimator and core: instructions per step (runs of 100 and 200 steps on
    QEMU, per function), the estimator's code and data bytes, its state, worst-case stack
    from -fstack-usage and the call graph, the painted stack's high-water mark of the whole
    test program, the library routines linked, and each goal met or not."""
    from firmware_sim.runners import bare_metal as bm
    from firmware_sim.runners import cortex_m as cm

    problem = cm.missing_tools()
    if problem:
        return {"skipped": problem}
    scenario = PAPER_SCENARIOS["trapezoid"](config, duration=1.0)
    table = {}
    for target in ("q31", "float32", "float64"):
        for estimator in BUILDERS:
            name = name_of(config, estimator)
            lib = build(generated / target, name)
            inputs = {k: v[:400] for k, v in scenario.inputs().items()}
            if target == "q31":
                inputs = lib.quantize(inputs)
            for core in cm.CORES:
                short = cm.build_firmware(generated / target, lib, core, inputs, 100, False)
                long = cm.build_firmware(generated / target, lib, core, inputs, 200, False)
                reporting = cm.build_firmware(generated / target, lib, core, inputs, 400, True)
                per_step, by_function = bm.per_step_instructions(short, long)
                sizes = bm.sizes(long, [name])
                stack, path = cm.worst_stack(long, f"{name}_step")
                routines = cm.linked_library_routines(long)
                figures = {
                    "instructions_per_step": per_step,
                    "instructions_per_step_by_function": dict(sorted(
                        by_function.items(), key=lambda kv: -kv[1])),
                    "code_bytes": sizes["estimator_text"],
                    "code_bytes_os": cm.code_bytes_at_os(generated / target, name, core),
                    "data_bytes": sizes["estimator_data"] + sizes["estimator_bss"],
                    "state_bytes": lib.ffi.sizeof(f"{name}_state_t"),
                    "stack_bytes": stack, "stack_path": path,
                    "program_stack_high_water_bytes": bm.run_report(reporting,
                                                                    lib).stack_high_water,
                    "functions_bytes": {k: v for k, v in bm.function_sizes(long).items()
                                        if k.startswith(name)},
                    "library_routines": routines,
                    "float_helpers": [r for r in routines if cm.FLOAT_HELPER.match(r)],
                    "division_helpers": [r for r in routines if cm.DIVISION_HELPER.match(r)],
                    "libm": [r for r in routines if r in cm.LIBM],
                }
                goals = {}
                goal = CORTEX_INSTRUCTION_GOALS.get((target, estimator, core))
                if goal:
                    goals["instructions_per_step"] = {"goal": f"at most {goal}",
                                                      "met": per_step <= goal}
                if core == "m4" and target == "q31":
                    for key, limit in CORTEX_SIZE_GOALS.items():
                        goals[key] = {"goal": f"at most {limit}", "met": figures[key] <= limit}
                    goals["no_float_division_libm"] = {"goal": "none linked", "met": not (
                        figures["float_helpers"] or figures["division_helpers"]
                        or figures["libm"])}
                figures["goals"] = goals
                table[f"{target}/{estimator}/{core}"] = figures
    for core, limit in CORTEX_RATIO_GOALS.items():
        for estimator in BUILDERS:
            _ratio_goal(table, estimator, core, limit)
    return table


def _ratio_goal(table: dict, estimator: str, core: str, limit: float) -> None:
    """q31 over float32 instructions per step of one estimator on one core, and its goal."""
    q31, float32 = (table[f"{t}/{estimator}/{core}"] for t in ("q31", "float32"))
    ratio = q31["instructions_per_step"] / float32["instructions_per_step"]
    q31["q31_over_float32"] = ratio
    q31["goals"]["q31_over_float32"] = {"goal": f"at most {limit:.3g}", "met": ratio <= limit}


def riscv(config: Config, generated: Path) -> dict:
    """Per estimator, q31 on RV32IMC: instructions per step (runs of 100 and 200 steps on
    QEMU, per function), the estimator's code bytes and the test program's stack high-water
    mark."""
    from firmware_sim.runners import bare_metal as bm
    from firmware_sim.runners import riscv as rv

    problem = rv.missing_tools()
    if problem:
        return {"skipped": problem}
    scenario = PAPER_SCENARIOS["trapezoid"](config, duration=1.0)
    table = {}
    for estimator in BUILDERS:
        name = name_of(config, estimator)
        lib = build(generated / "q31", name)
        inputs = lib.quantize({k: v[:400] for k, v in scenario.inputs().items()})
        short, long, reporting = (rv.build_firmware(generated / "q31", lib, inputs, steps,
                                                    steps == 400) for steps in (100, 200, 400))
        per_step, by_function = bm.per_step_instructions(short, long)
        table[f"q31/{estimator}"] = {
            "instructions_per_step": per_step,
            "instructions_per_step_by_function": dict(sorted(by_function.items(),
                                                             key=lambda kv: -kv[1])),
            "code_bytes": bm.sizes(long, [name])["estimator_text"],
            "program_stack_high_water_bytes": bm.run_report(reporting, lib).stack_high_water}
    return table
