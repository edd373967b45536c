"""`smo-codegen bench`: speed and accuracy figures of smo-codegen (the numbers docs/ quotes).

    smo-codegen bench [--quick | --variants | --design | --section NAME] [--json] [--out FILE]
                      [--markdown FILE]

`--section NAME` measures one section alone; `--markdown FILE` writes what was measured as
the Markdown page docs/results/NAME.md is (codegen/bench/markdown.py), the commit measured
in its header, so that no figure of docs/ is pasted by hand.

The estimators are generated from the configuration into a temporary directory and compiled
there, so the figures are of exactly what `generate` writes.

Speed: `generate --target all` wall time; the float64 and float32 estimators through cffi
(NAME_run alone, samples/s); the batched float64 reference (sample-steps/s at batch 256).
Accuracy: RMS, bias, max and 99th percentile of F_hat - F against the simulated truth on the
paper scenarios (20 s), for the reference and the generated float64 and float32 C, with the
RMS split into standstill (true v == 0) and motion faster than 2 cm/s.
q31 formats: per estimator, output and state, the format and LSB under the ranges derived
from the envelope against those of the earlier simulated rule, and the bits given up.
q31: `generate --target q31` wall time (range analysis included), the Python integer model
(sample-steps/s at batch 256), the q31 C through cffi, and the operations of one step.
Faults: per sensor fault of firmware_sim/world/faults.py, the status bits, largest estimate
and recovery time. Cortex-M: per target, estimator and core, the figures of
firmware_sim/runners/cortex_m.py. RISC-V: per estimator, q31 on RV32IMC
(firmware_sim/runners/riscv.py): instructions per step, code.
Envelope: per estimator (STA, HOSM N = 3, 4, 5) and plant (paper, heavy), on the scenarios of
firmware_sim/world/envelope_scenarios.py with their own configurations (not --config): RMS of
F_hat - F for the float64 reference and the q31 integer model, their ratio, the samples with
STATE_SATURATED, and per state the float64 hull's magnitude over the q31 range's.
Variants (issue 14; alone with --variants): `standstill`, every standstill rule against the
paper's friction machine, RMS by holding, moving and reversing samples of the scenarios of
firmware_sim/world/standstill_scenarios.py and the paper's; `standstill_unseen`, "hold" on runs
no rule was tuned on (a hard stop from 0.8 m/s, 500 Hz, 5 kHz, a 40 kg mass);
`standstill_sensors`, the paper's semantics and "hold" on stroke sensors of 12 to 18 bits
with matching noise on examples/press (not --config; its duty cycle, long holds and the
creep at twice the band: RMS, its share of the peak, holding and moving); `hosm_filter`,
HOSM with eq. (29)
against "inertia" and STA, and the pressure low-pass on noisier pressure sensors;
`variants_q31`, each variant's q31 integer model against its float64 (firmware_sim/
variants_check.py).
Design (alone with --design): `press_design`, the design tune --duty-cycle writes per stroke
sensor grade on the press of examples/press, judged on its second job (codegen/bench/
press_design.py), and tune's wall time on the press's 58.8 s cycle.
Goals: generate all < 5 s, float64 STA >= 1e7 samples/s, reference >= 1e6 at batch 256
(issue 2); generate q31 < 10 s, integer model >= 2e5 at batch 256 (issue 3); instructions
per step, code, state and stack on the cores (issue 5), each reported met or not.
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from codegen.bench.budget import check_budget
from codegen.bench.envelope_check import VARIANTS, run_envelope
from codegen.bench.markdown import markdown_page
from codegen.bench.press_design import press_design
from codegen.bench.variants_check import (
    hosm_filter,
    press_example,
    standstill,
    standstill_sensors,
    standstill_unseen,
    variants_q31,
)
from codegen.cli.common import dump_json
from codegen.config import Config, load_config
from codegen.fixed.analysis import input_intervals
from codegen.fixed.formats import Rounding
from codegen.fixed.integer_model import IntegerModel
from codegen.fixed.lower_program import lower_program
from codegen.model.estimators import hosm_estimator, sta_estimator
from codegen.output import check_not_inputs, check_writable, write_files
from codegen.pipeline import TARGETS, fixed_programs, generate
from codegen.program import build_program
from codegen.reference import run_reference
from codegen.verify.metrics import error_metrics
from firmware_sim.runners.harness import build
from firmware_sim.world.envelope_scenarios import PLANTS
from firmware_sim.world.faults import CATALOGUE, apply_faults, recovery_time
from firmware_sim.world.scenarios import PAPER_SCENARIOS, st_bench_scenario
from firmware_sim.world.state_hulls import simulated_ranges

DESCRIPTION = ("Measure speed (generate, the compiled estimators, the batched reference, the "
               "q31 integer model), accuracy against the simulated truth, equivalence of the "
               "targets, the q31 error budget, the sensor faults, q31 on the envelope "
               "scenarios, and the cost on emulated "
               "Cortex-M4F, M3 and M0 cores (instructions per step, code, state, stack, linked "
               "routines) and of q31 on RV32IMC; print them, or JSON with --json. --quick: "
               "speed only.")

BUILDERS = {"sta": sta_estimator, "hosm": hosm_estimator}
#: figure: (goal, "at most" or "at least")
GOALS = {"generate_all_s": (5.0, "at most"), "float64_sta_samples_per_s": (1e7, "at least"),
         "reference_sample_steps_per_s_batch256": (1e6, "at least"),
         "generate_q31_s": (10.0, "at most"),
         "integer_model_sample_steps_per_s_batch256": (2e5, "at least")}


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


def q31_figures(config: Config, generated: Path, scenario) -> dict:
    """Integer model speed at batch 256 and operation counts of one step, per estimator."""
    models = [BUILDERS[e](config) for e in BUILDERS]
    fixed = fixed_programs(config, [build_program(m) for m in models])
    figures = {}
    for estimator, program in zip(BUILDERS, fixed, strict=True):
        lib = build(generated / "q31", name_of(config, estimator))
        words = lib.quantize({k: v[:400] for k, v in scenario.inputs().items()})
        batch = {k: np.repeat(v[:, None], 256, axis=1) for k, v in words.items()}
        start = time.perf_counter()
        IntegerModel(program).run(batch)
        figures[f"integer_model_{estimator}_sample_steps_per_s_batch256"] = (
            400 * 256 / (time.perf_counter() - start))
        figures[f"q31_{estimator}_operations_per_step"] = {
            "total": len(program.step_ops), **program.op_count()}
    return figures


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
            for field in ("force", "velocity", "acceleration", "friction"):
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


#: The q31 speed goals per (estimator, core): instructions per step at most.
CORTEX_INSTRUCTION_GOALS = {("q31", "sta", "m0"): 2000, ("q31", "hosm", "m0"): 2500,
                            ("float32", "sta", "m4"): 550}
#: ... and per core, q31's instructions per step over the generated float32's of the same
#: estimator, measured in the same run, at most: M4F (an FPU) 1.25, M3 (soft float) 1/6.
CORTEX_RATIO_GOALS = {"m4": 1.25, "m3": 1 / 6}
#: Size goals on the M4 (code built with -Os, as firmware built for size is).
CORTEX_SIZE_GOALS = {"code_bytes_os": 3072, "state_bytes": 128, "stack_bytes": 96}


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


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="TOML configuration (default: the built-in paper parameters)")
    p.add_argument("--quick", action="store_true",
                   help="one repeat each, speed only (no accuracy, equivalence, budget, faults, "
                   "Cortex-M or envelope)")
    p.add_argument("--variants", action="store_true",
                   help="only the figures of the standstill and HOSM filter variants "
                   "(sections standstill, standstill_unseen, standstill_sensors, "
                   "hosm_filter, variants_q31)")
    p.add_argument("--design", action="store_true",
                   help="only section press_design: tune --duty-cycle's design per stroke "
                   "sensor grade on the press of examples/press, judged on its second job, "
                   "float64 and q31, and tune's wall time")
    p.add_argument("--section", metavar="NAME", choices=sorted(SECTIONS),
                   help="only this section: " + ", ".join(sorted(SECTIONS)))
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--out", metavar="FILE", help="also write the JSON to FILE")
    p.add_argument("--markdown", metavar="FILE",
                   help="also write the figures as a Markdown page (docs/results/NAME.md), "
                   "with the commit measured in its header")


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


def measure(config: Config, config_path: str | None, generated: Path, quick: bool) -> dict:
    report = speed_figures(config, config_path, generated, 1 if quick else 3)
    if not quick:
        for name, (_, section) in SECTIONS.items():
            if name != "speed":
                report[name] = section(config, generated)
    return report


def speed_figures(config: Config, config_path: str | None, generated: Path,
                  repeats: int) -> dict:
    """The speed section: wall times, throughputs and the goals they meet."""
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
    return {"speed": speed, "goals": goals,
            "q31_operations_per_step": {k: v for k, v in q31.items()
                                        if k.endswith("operations_per_step")}}


def variants(config: Config) -> dict:
    """The sections of the variants of issue 14 (codegen/bench/variants_check.py); the
    sensor grades on examples/press, whatever the configuration."""
    return {"standstill": standstill(config), "standstill_unseen": standstill_unseen(config),
            "standstill_sensors": standstill_sensors(*press_example()),
            "hosm_filter": hosm_filter(config), "variants_q31": variants_q31(config)}


#: Every section but speed, in the order of the full bench: name: (whether it measures the
#: generated C, what measures it from the configuration and the generated directory).
SECTIONS: dict[str, tuple[bool, Callable[[Config, Path], dict]]] = {
    "speed": (True, lambda config, generated: {}),  # speed_figures, which times generate too
    "accuracy": (True, accuracy),
    "equivalence": (True, equivalence),
    "q31_error_budget": (False, lambda config, generated: error_budget(config)),
    "q31_formats": (False, lambda config, generated: q31_formats(config)),
    "faults": (False, lambda config, generated: faults(config)),
    "cortex_m": (True, cortex_m),
    "riscv": (True, riscv),
    "envelope": (False, lambda config, generated: envelope()),
    "standstill": (False, lambda config, generated: standstill(config)),
    "standstill_unseen": (False, lambda config, generated: standstill_unseen(config)),
    "standstill_sensors": (False, lambda config, generated: standstill_sensors(
        *press_example())),
    "hosm_filter": (False, lambda config, generated: hosm_filter(config)),
    "variants_q31": (False, lambda config, generated: variants_q31(config)),
    "press_design": (False, lambda config, generated: press_design()),
}


def section(config: Config, config_path: str | None, name: str) -> dict:
    """One section alone, generating the estimators only when it measures them."""
    needs_generated, measure_section = SECTIONS[name]
    if not needs_generated:
        return {name: measure_section(config, Path())}
    with tempfile.TemporaryDirectory() as work:
        generated = Path(work)
        generate(config, generated, list(TARGETS))
        if name == "speed":
            return speed_figures(config, config_path, generated, 3)
        return {name: measure_section(config, generated)}


def _lines(prefix: str, value: object) -> list[str]:
    if isinstance(value, dict):
        return [line for key, inner in value.items()
                for line in _lines(f"{prefix}/{key}" if prefix else str(key), inner)]
    shown = f"{value:.4g}" if isinstance(value, float) else str(value)
    return [f"{prefix}: {shown}"]


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    outputs = [Path(f) for f in (args.out, args.markdown) if f]
    if outputs:
        check_not_inputs([args.config], [str(f) for f in outputs])
        check_writable(outputs)  # now, not after the whole bench
    if args.section:
        report = section(config, args.config, args.section)
    elif args.variants:
        report = variants(config)
    elif args.design:
        report = {"press_design": press_design()}
    else:
        with tempfile.TemporaryDirectory() as work:
            generated = Path(work)
            generate(config, generated, list(TARGETS), st_bench=st_bench_scenario(config))
            report = measure(config, args.config, generated, args.quick)
    text = dump_json(report)
    files = {Path(args.out): text + "\n"} if args.out else {}
    if args.markdown:
        files[Path(args.markdown)] = markdown_page(report, bench_command(args), args.config)
    if files:
        write_files(files)
    print(text if args.json else "\n".join(_lines("", report)))
    return 0


def bench_command(args: argparse.Namespace) -> str:
    """The command line that measured the page, as its header says it."""
    words = ["smo-codegen", "bench"]
    for flag in ("quick", "variants", "design"):
        if getattr(args, flag):
            words.append(f"--{flag}")
    for option in ("config", "section", "markdown"):
        if getattr(args, option):
            words += [f"--{option}", getattr(args, option)]
    return shlex.join(words)
