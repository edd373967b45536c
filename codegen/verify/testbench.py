"""The generated test bench (`generate --testbench`): for each estimator NAME_testbench.c and
its vectors NAME_vectors.h/.c, and a CMakeLists.txt that builds the estimators as a library
and registers each test bench with CTest. Plain C99 and the standard library, so it runs on
a host, under an emulator or on a board with semihosting.

The vectors are the first `samples` samples of the data: a recording, a duty cycle's simulated
response or a built-in scenario. q31: the inputs as q31 words and what the integer model
outputs in closed loop from the first sample. float64 and float32: the inputs, the float64
reference's state before each step (and after the last), its outputs and status, and the
per-step tolerance (codegen/verify/tolerance.py) as a constant per field, plus for float32
the effect of e's rounding per sample.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from codegen.config import Config
from codegen.errors import UserError
from codegen.fixed.integer_model import IntegerModel
from codegen.fixed.lower_program import FixedProgram
from codegen.model.blocks import StepModel
from codegen.pipeline import fixed_programs
from codegen.program import StepProgram
from codegen.records.counts import step_inputs
from codegen.records.scenario import Scenario
from codegen.reference import run_reference
from codegen.rendering import render
from codegen.targets.c_common import preamble
from codegen.verify.tolerance import ULPS, injection_differences, per_step_tolerance

DEFAULT_SAMPLES = 2000
C_TARGETS = ("float64", "float32", "q31")
OUTPUTS = ("force", "velocity", "acceleration", "friction")


def sample_count(data: Scenario, targets: list[str], requested: int | None,
                 label: str) -> int:
    """How many samples the test benches hold: `requested`, or DEFAULT_SAMPLES (at most what
    the data hold) when not given. More than the data hold is refused rather than quietly
    cut, so that a CI job gets the check it asked for. A float test bench also needs the
    state after its last sample, so one sample fewer is available to it."""
    floats = any(t in C_TARGETS and t != "q31" for t in targets)
    available = len(data.t) - (1 if floats else 0)
    if available < 2:
        raise UserError(f"{label}: {len(data.t)} sample(s); the test bench needs "
                        f"{2 + int(floats)}")
    if requested is None:
        return min(DEFAULT_SAMPLES, available)
    if requested < 2:
        raise UserError(f"--samples {requested}: allowed: 2 or more")
    if requested > available:
        extra = " (a float test bench also needs the sample after its last)" if floats else ""
        raise UserError(f"--samples {requested}: {label} holds {len(data.t)} samples; "
                        f"allowed: 2 to {available}{extra}")
    return requested


def _double(value: float) -> str:
    """The exact hex literal, without the mantissa's trailing zeros (0x1.8p-3)."""
    return re.sub(r"\.?0+p", "p", float(value).hex())


def _literal(value: float, target: str) -> str:
    """A value of the target's C type, exactly (hex floats)."""
    if target == "q31":
        return str(int(value)) if value != -(2**31) else "(-2147483647 - 1)"
    if target == "float32":
        return _double(float(np.float32(value))) + "f"
    return _double(value)


def _row(values: dict[str, np.ndarray], fields: list[str], k: int, target: str) -> str:
    """One struct initializer, the fields in declaration order (0 for those not given)."""
    return "{" + ", ".join(_literal(values[f][k], target) if f in values else "0"
                           for f in fields) + "}"


def state_fields(header: str, name: str) -> list[str]:
    """The fields of NAME_state_t in the order the header declares them."""
    match = re.search(r"typedef struct \{([^}]*)\} " + name + r"_state_t;", header)
    if match is None:
        raise RuntimeError(f"{name}.h: no {name}_state_t found")
    return re.findall(r"^\s*\w+ (\w+);", match.group(1), re.M)


def _rounded_up(values: np.ndarray) -> np.ndarray:
    """float32 values no smaller than the float64 ones (a tolerance must not shrink)."""
    single = values.astype(np.float32)
    low = single.astype(np.float64) < values
    single[low] = np.nextafter(single[low], np.float32(np.inf))
    return single


def _window(config: Config, data: Scenario, samples: int, extra: int
            ) -> dict[str, np.ndarray]:
    """The first samples of the recording, as the step takes them (counts in counts mode)."""
    return {c: v[:samples + extra] for c, v in step_inputs(config, data.inputs()).items()}


def _context(program: StepProgram, config: Config, target: str, data: Scenario,
             count: int, regenerate: str) -> dict:
    lines = preamble(program, config, target)
    lines[-1] = f"Regenerate with: {regenerate}"
    return {"preamble": lines, "name": program.name, "upper": program.name.upper(),
            "target": target, "count": count, "recording": data.name, "outputs": list(OUTPUTS),
            "t0": f"{data.t[0]:g}", "fs": f"{data.fs:g}", "t0_literal": _double(data.t[0]),
            "fs_literal": _double(data.fs)}


def q31_vectors(program: StepProgram, fixed: FixedProgram, config: Config, header: str,
                data: Scenario, samples: int, regenerate: str) -> dict[str, str]:
    """{file name: text} of the q31 test bench: closed loop, exact."""
    from firmware_sim.runners.harness import (  # a runner's, only for a test bench
        frac_bits,
        quantize,
    )

    words = quantize(_window(config, data, samples, 0), frac_bits(header, program.name))
    model = IntegerModel(fixed)
    expected = model.run(words)
    count = len(words["x"])
    context = {**_context(program, config, "q31", data, count, regenerate),
               "closed_loop": True,
               "inputs": [_row(words, list(words), k, "q31") for k in range(count)],
               "expected": [_row(expected, list(OUTPUTS), k, "q31")[:-1]
                            + f", {int(expected['status'][k])}u}}" for k in range(count)]}
    return _render(program.name, context)


def float_vectors(model: StepModel, program: StepProgram, config: Config, target: str,
                  header: str, data: Scenario, samples: int, regenerate: str
                  ) -> dict[str, str]:
    """{file name: text} of a float test bench: one step from the reference's state."""
    window = _window(config, data, samples, 1)  # one sample more: the state after the last step
    ref = run_reference(model, window, record_states=True)
    count = min(samples, len(window["x"]) - 1)
    states = {n: v[:, 0] for n, v in ref.states.items()}
    before = {n: v[:count] for n, v in states.items()}
    inputs = {c: v[:count] for c, v in window.items()}
    expected = {n: v[:count, 0] for n, v in ref.outputs.items()}
    allowed = per_step_tolerance(target, model, inputs, expected, before)
    jumps = (injection_differences(model, inputs["x"], before) if target == "float32" else {})
    base = {f: float(np.min(allowed[f] - jumps.get(f, 0.0))) for f in allowed}
    names = list(states)
    tolerance = f"{ULPS[target]:g} ULP of the field's scale"
    if jumps:
        tolerance += ", plus the float32 rounding of e per sample (_jump_t)"
    context = {**_context(program, config, target, data, count, regenerate),
               "closed_loop": False, "states": names, "jumps": list(jumps),
               "tolerance": tolerance, "first_state": names[0],
               "inputs": [_row(inputs, list(inputs), k, target) for k in range(count)],
               "expected": ["{" + ", ".join(_double(expected[f][k]) for f in OUTPUTS)
                            + f", {int(ref.status[k, 0])}u}}" for k in range(count)],
               "states_rows": [_row(states, state_fields(header, program.name), k, target)
                               for k in range(count + 1)],
               "base": "{" + ", ".join(_double(base[f]) for f in [*OUTPUTS, *names]) + "}",
               "jump_rows": [_row({f: _rounded_up(v) for f, v in jumps.items()}, list(jumps),
                                  k, "float32") for k in range(count)]}
    return _render(program.name, context)


def _render(name: str, context: dict) -> dict[str, str]:
    return {f"{name}_testbench.c": render("testbench/testbench.c.jinja", **context),
            f"{name}_vectors.h": render("testbench/vectors.h.jinja", **context),
            f"{name}_vectors.c": render("testbench/vectors.c.jinja", **context)}


def testbench_files(config: Config, rendered: dict[Path, str], targets: list[str],
                    models: list[StepModel], programs: list[StepProgram], data: Scenario,
                    samples: int, regenerate: str) -> dict[Path, str]:
    """{relative path: text} of the test benches and CMakeLists.txt of each C target in
    `targets`, beside the `rendered` estimators (nothing written); `samples` as
    sample_count allows it."""
    sample_count(data, targets, samples, data.name)
    files: dict[Path, str] = {}
    for target in targets:
        if target not in C_TARGETS:
            continue
        lowered = fixed_programs(config, programs) if target == "q31" else programs
        for model, program, fixed in zip(models, programs, lowered, strict=True):
            header = rendered[Path(target) / f"{program.name}.h"]
            if target == "q31":
                texts = q31_vectors(program, fixed, config, header, data, samples, regenerate)
            else:
                texts = float_vectors(model, program, config, target, header, data, samples,
                                      regenerate)
            files.update({Path(target) / n: t for n, t in texts.items()})
        lines = preamble(programs[0], config, target)
        lines[-1] = f"Regenerate with: {regenerate}"
        files[Path(target) / "CMakeLists.txt"] = render(
            "testbench/CMakeLists.txt.jinja", preamble=lines, target=target,
            names=[p.name for p in programs], needs_libm=target != "q31")
    return files
