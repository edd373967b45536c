"""The PLC targets st-lreal and st-real: the step program printed as one IEC 61131-3
FUNCTION_BLOCK, a test bench PROGRAM that replays stored float64-reference vectors, and both
as PLCopen TC6 XML.

The block keeps the C targets' semantics: it initialises from its inputs on the first call
(and whenever `reset` is TRUE), clamps inputs to their declared ranges, and skips a step
whose input is not finite. ST has no isfinite(); ABS(v) <= the largest finite value is FALSE
for NaN and for both infinities under IEEE 754, which is what the PLCs' REAL and LREAL are.
A skipped step leaves the state and the outputs (which a function block keeps between
calls) as they were and reports NON_FINITE_INPUT alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import sympy as sp

from codegen import __version__
from codegen.backends.c_common import INPUT_UNITS, OUTPUT_UNITS
from codegen.backends.c_float import NON_FINITE
from codegen.config import Config
from codegen.model.blocks import StepModel, non_finite_bit
from codegen.printers.st import ST_TYPES, StStatements, StType
from codegen.program import StepProgram
from codegen.reference import run_reference
from codegen.rendering import render
from firmware_sim.scenarios import PAPER_SCENARIOS, Scenario

#: Samples of the test bench (at fs): the first second of the paper's trapezoid scenario
#: at 2 kHz, which starts a move under a rising load.
TESTBENCH_SAMPLES = 2000
TESTBENCH_SCENARIO = "trapezoid"
RESET = "reset"
INITIALISED = "initialised"


def comment_text(text: str) -> str:
    """Text that cannot end or nest an ST comment `(* ... *)`."""
    return text.replace("(*", "( *").replace("*)", "* )")


@dataclass(frozen=True)
class StVariable:
    name: str
    type: str
    comment: str = ""
    initial: str | None = None  # ST text of the initial value
    elements: tuple[str, ...] | None = None  # the initial values of an ARRAY

    def __post_init__(self) -> None:
        object.__setattr__(self, "comment", comment_text(self.comment))


@dataclass(frozen=True)
class VarBlock:
    """One VAR section: its keyword (VAR_INPUT, VAR CONSTANT, ...) and PLCopen list name."""

    keyword: str
    xml_list: str
    constant: bool
    variables: tuple[StVariable, ...]


@dataclass(frozen=True)
class Tolerance:
    """|actual - expected| <= absolute + relative |expected|, per output."""

    output: str
    relative: float
    absolute: float


def status_constant(flag: str) -> str:
    return f"STATUS_{flag}"


def _flags(program: StepProgram) -> list[tuple[str, int, str]]:
    flags = [(f.name, f.bit, f.meaning) for f in program.flags]
    return [*flags, (NON_FINITE[0], non_finite_bit(program.flags), NON_FINITE[1])]


def _state_writes(statements: StStatements, program: StepProgram) -> None:
    """Every next state computed from the values before the step, then stored: a state is
    stored only after every update that reads its old value (direct form I shifts w2 := w1
    before w1 := w); a cycle goes through temporaries."""
    state_names = [s.name for s in program.states]
    texts = {name: statements.expression(expr) for name, expr in program.results("state")}
    reads = {name: {s.name for s in expr.free_symbols} & set(state_names) - {name}
             for name, expr in program.results("state")}
    pending = list(texts)
    while pending:
        ready = [n for n in pending if not any(n in reads[m] for m in pending if m != n)]
        if not ready:  # a cycle: hold every pending value in a temporary first
            for name in pending:
                temp = statements.new_temporary(boolean=False)
                statements.line(f"{temp} := {texts[name]};")
                texts[name] = temp
            ready = pending
        for name in ready:
            statements.line(f"{name} := {texts[name]};")
        pending = [n for n in pending if n not in ready]


def _finite(st_type: StType, name: str) -> str:
    return f"(ABS({name}) <= {st_type.largest})"


def function_block(program: StepProgram, config: Config, st_type: StType
                   ) -> tuple[list[VarBlock], list[str]]:
    """The block's declarations and body lines."""
    t = st_type.name
    names = {s.name for s in program.states} | set(program.inputs) | set(program.outputs)
    names |= {s.name for s, _ in program.step.temporaries + program.init.temporaries}
    names |= {RESET, INITIALISED, "status"}
    init_inputs = {n: f"init_{n}" for n in program.inputs}
    names |= set(init_inputs.values())
    init = StStatements(st_type, names)
    for name, temp in init_inputs.items():
        low = st_type.literal(getattr(config.ranges, name)[0])
        init.line(f"IF {_finite(st_type, name)} THEN")
        init.line(f"{temp} := {name};", 1)
        init.line("ELSE")
        init.line(f"{temp} := {low};", 1)
        init.line("END_IF;")
    to_init = {sp.Symbol(n, real=True): sp.Symbol(temp, real=True)
               for n, temp in init_inputs.items()}
    for symbol, expr in program.init.temporaries:
        init.assign(symbol.name, expr.xreplace(to_init))
    for name, expr in program.init.results:
        init.assign(name, expr.xreplace(to_init))
    for name in program.outputs:
        init.line(f"{name} := {st_type.literal(0.0)};")
    init.line(f"{INITIALISED} := TRUE;")

    step = StStatements(st_type, init.reserved)
    for symbol, expr in program.step.temporaries:
        step.assign(symbol.name, expr)
    for name, expr in program.results("out"):
        step.assign(name, expr)
    step.line("status := 16#0;")
    for name, expr in program.results("flag"):
        step.line(f"IF {step.expression(expr)} THEN")
        step.line(f"status := status OR {status_constant(name)};", 1)
        step.line("END_IF;")
    _state_writes(step, program)

    finite = " AND ".join(_finite(st_type, n) for n in program.inputs)
    body = [f"IF {RESET} OR NOT {INITIALISED} THEN", *(f"    {line}" for line in init.lines),
            "END_IF;", f"IF {finite} THEN", *(f"    {line}" for line in step.lines), "ELSE",
            f"    status := {status_constant(NON_FINITE[0])};", "END_IF;"]

    ranges = {name: getattr(config.ranges, name) for name in INPUT_UNITS}
    inputs = [StVariable(n, t, f"{INPUT_UNITS[n][1]}, {INPUT_UNITS[n][0]}; declared range "
                               f"[{ranges[n][0]:g}, {ranges[n][1]:g}]") for n in program.inputs]
    inputs.append(StVariable(RESET, "BOOL", "TRUE: initialise again from this call's inputs"))
    outputs = [StVariable(n, t, f"{OUTPUT_UNITS[n][1]}, {OUTPUT_UNITS[n][0]}")
               for n in program.outputs]
    outputs.append(StVariable("status", "DWORD", "STATUS_* bits, 0 for a clean step"))
    states = [StVariable(s.name, t, s.meaning) for s in program.states]
    states.append(StVariable(INITIALISED, "BOOL", "FALSE until the first call has initialised",
                             "FALSE"))
    boolean = {s.name for s, e in program.step.temporaries + program.init.temporaries
               if isinstance(e, sp.logic.boolalg.Boolean)}
    temporaries = [StVariable(n, t) for n in init_inputs.values()]
    temporaries += [StVariable(s.name, "BOOL" if s.name in boolean else t)
                    for s, _ in program.init.temporaries + program.step.temporaries]
    temporaries += [StVariable(n, "BOOL" if b else t)
                    for n, b in init.temporaries + step.temporaries]
    constants = [StVariable(status_constant(n), "DWORD", meaning, f"16#{1 << bit:X}")
                 for n, bit, meaning in _flags(program)]
    blocks = [VarBlock("VAR_INPUT", "inputVars", False, tuple(inputs)),
              VarBlock("VAR_OUTPUT", "outputVars", False, tuple(outputs)),
              VarBlock("VAR", "localVars", False, tuple(states)),
              VarBlock("VAR_TEMP", "tempVars", False, tuple(temporaries)),
              VarBlock("VAR CONSTANT", "localVars", True, tuple(constants))]
    return blocks, body


@lru_cache(maxsize=4)
def _testbench_scenario(config: Config) -> Scenario:
    """The bench's scenario, simulated once for both estimators and both types."""
    duration = TESTBENCH_SAMPLES / config.fs
    return PAPER_SCENARIOS[TESTBENCH_SCENARIO](config, duration=duration)


def testbench_vectors(model: StepModel, config: Config, st_type: StType
                      ) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], np.ndarray]:
    """Inputs as the PLC's type holds them, and the float64 reference's outputs and status
    on exactly those inputs."""
    inputs = {n: v[:TESTBENCH_SAMPLES].astype(st_type.numpy).astype(np.float64)
              for n, v in _testbench_scenario(config).inputs().items()}
    ref = run_reference(model, inputs)
    return inputs, {n: v[:, 0] for n, v in ref.outputs.items()}, ref.status[:, 0]


def tolerances(st_type: StType, expected: dict[str, np.ndarray]) -> list[Tolerance]:
    """Per output: a relative tolerance, and an absolute one of the same fraction of the
    output's peak over the vectors (a value that crosses 0 has no relative scale)."""
    fractions = LREAL_FRACTIONS if st_type.numpy is np.float64 else REAL_FRACTIONS
    return [Tolerance(n, fractions[n], fractions[n] * max(float(np.max(np.abs(v))), 1.0))
            for n, v in expected.items()]


#: LREAL: room for a PLC whose EXP and LN round differently from glibc's, which the HOSM
#: loop amplifies (README, "Why HOSM is checked per step"): 1e-6, where the executor's LREAL
#: stays within 1e-8 of the peak over the bench's second.
LREAL_FRACTIONS = dict.fromkeys(("force", "velocity", "acceleration", "friction"), 1e-6)
#: REAL: float32 decides sign(e) differently where the position estimate has converged
#: below float32's resolution of x, and at standstill the friction state machine follows
#: those switches (README, "The PLC targets"): over the bench's second the executor's REAL
#: STA moves force and velocity by up to 1.6 % of their peaks, acceleration by 8 % and
#: friction by 11 %.
REAL_FRACTIONS = {"force": 0.05, "velocity": 0.05, "acceleration": 0.25, "friction": 0.25}


def testbench(program: StepProgram, model: StepModel, config: Config, st_type: StType
              ) -> tuple[list[VarBlock], list[str], list[Tolerance]]:
    """A PROGRAM that feeds one stored sample per call to the block and compares."""
    inputs, expected, status = testbench_vectors(model, config, st_type)
    tolerance = tolerances(st_type, expected)
    count = len(status)
    array = f"ARRAY[1..{count}] OF {st_type.name}"

    def values(data: np.ndarray) -> tuple[str, ...]:
        return tuple(st_type.number(v) if v >= 0 else f"-{st_type.number(-v)}" for v in data)

    vectors = [StVariable(f"IN_{n.upper()}", array, f"input {n}", elements=values(v))
               for n, v in inputs.items()]
    vectors += [StVariable(f"EXPECTED_{n.upper()}", array, f"float64 reference {n}",
                           elements=values(v)) for n, v in expected.items()]
    vectors.append(StVariable("EXPECTED_STATUS", f"ARRAY[1..{count}] OF DWORD",
                              "float64 reference status",
                              elements=tuple(f"16#{int(s):X}" for s in status)))
    constants = [StVariable("N_SAMPLES", "DINT", "samples replayed, one per call", str(count))]
    for tol in tolerance:
        upper = tol.output.upper()
        constants += [StVariable(f"REL_TOL_{upper}", st_type.name, f"relative tolerance of "
                                 f"{tol.output}", st_type.literal(tol.relative)),
                      StVariable(f"ABS_TOL_{upper}", st_type.name, f"absolute tolerance of "
                                 f"{tol.output}", st_type.literal(tol.absolute))]
    outputs = [StVariable("done", "BOOL", "TRUE once every sample has been replayed", "FALSE"),
               StVariable("passed", "BOOL", "TRUE when done and every sample was within "
                          "tolerance", "FALSE"),
               StVariable("first_failure", "DINT", "the first sample out of tolerance, 0 "
                          "for none", "0"),
               StVariable("failures", "DINT", "samples out of tolerance so far", "0")]
    local = [StVariable("observer", program.name, "the block under test"),
             StVariable("k", "DINT", "the next sample", "1"),
             StVariable("ok", "BOOL", "this sample within tolerance")]
    checks = [f"(ABS(observer.{t.output} - EXPECTED_{t.output.upper()}[k]) <= "
              f"ABS_TOL_{t.output.upper()} + REL_TOL_{t.output.upper()} * "
              f"ABS(EXPECTED_{t.output.upper()}[k]))" for t in tolerance]
    checks.append("(observer.status = EXPECTED_STATUS[k])")
    call = ", ".join(f"{n} := IN_{n.upper()}[k]" for n in inputs)
    body = ["IF NOT done THEN",
            f"    observer({call}, {RESET} := FALSE);",
            f"    ok := {' AND '.join(checks)};",
            "    IF NOT ok THEN",
            "        failures := failures + 1;",
            "        IF first_failure = 0 THEN",
            "            first_failure := k;",
            "        END_IF;",
            "    END_IF;",
            "    k := k + 1;",
            "    IF k > N_SAMPLES THEN",
            "        done := TRUE;",
            "        passed := failures = 0;",
            "    END_IF;",
            "END_IF;"]
    blocks = [VarBlock("VAR_OUTPUT", "outputVars", False, tuple(outputs)),
              VarBlock("VAR", "localVars", False, tuple(local)),
              VarBlock("VAR CONSTANT", "localVars", True, tuple(constants + vectors))]
    return blocks, body, tolerance


def preamble(program: StepProgram, config: Config, target: str) -> list[str]:
    return [f"Generated by smo-codegen {__version__}, target {target}: do not edit.",
            f"Estimator: {program.description}.",
            f"Configuration: {config.source}, values digest {config.digest()}.",
            f"Regenerate with: generate --target {target}",
            f"Sampling: call once per sample at fs = {config.fs:g} Hz (a cyclic task of "
            f"{1e3 / config.fs:g} ms); a task at another rate needs sampling.fs regenerated."]


def _xml_type(type_text: str) -> dict:
    """A declared type as the PLCopen template needs it."""
    if type_text.startswith("ARRAY"):
        bounds, base = type_text[len("ARRAY["):].split("] OF ")
        lower, upper = bounds.split("..")
        return {"array": True, "lower": lower, "upper": upper, "base": base}
    elementary = type_text in ("BOOL", "DWORD", "DINT", "REAL", "LREAL")
    return {"array": False, "elementary": elementary, "name": type_text}


def render_st_target(program: StepProgram, model: StepModel, config: Config, target: str
                     ) -> dict[str, str]:
    """{file name: text} for one estimator in one PLC target."""
    st_type = ST_TYPES[target]
    head = preamble(program, config, target)
    fb_blocks, fb_body = function_block(program, config, st_type)
    tb_blocks, tb_body, tolerance = testbench(program, model, config, st_type)
    tb_name = f"{program.name}_testbench"
    notes = [f"Test bench of {program.name}: {TESTBENCH_SAMPLES} samples of the "
             f"{TESTBENCH_SCENARIO} scenario, one per call; expected values from the float64 "
             "reference. Pass: |actual - expected| <= ABS_TOL + REL_TOL * |expected| for each "
             "output, and the status word equal:",
             *(f"  {t.output}: relative {t.relative:g}, absolute {t.absolute:.6g}"
               for t in tolerance)]
    head = [comment_text(line) for line in head]
    fb_text = render("estimator.st.jinja", preamble=head, kind="FUNCTION_BLOCK",
                     name=program.name, blocks=fb_blocks, body=fb_body,
                     notes=[f"Standard functions used: only SQRT, EXP, LN and ABS; "
                            "non-finite inputs are detected as ABS(v) > the largest "
                            f"{st_type.name} (IEEE 754 comparison)."])
    tb_text = render("estimator.st.jinja", preamble=head, kind="PROGRAM", name=tb_name,
                     blocks=tb_blocks, body=tb_body, notes=[comment_text(n) for n in notes])
    pous = [{"name": program.name, "type": "functionBlock", "blocks": fb_blocks,
             "body": "\n".join(fb_body), "documentation": program.description},
            {"name": tb_name, "type": "program", "blocks": tb_blocks,
             "body": "\n".join(tb_body), "documentation": notes[0]}]
    xml = render("plcopen.xml.jinja", preamble=head, project=program.name, pous=pous,
                 version=__version__, xml_type=_xml_type)
    return {f"{program.name}.st": fb_text, f"{tb_name}.st": tb_text,
            f"{program.name}.xml": xml}
