"""The q31 C target: the lowered fixed-point program printed into the SPEC.md section 5 API,
with int32_t fields, *_FRAC_BITS macros and the kernel header smo_fixed.h beside it."""

from __future__ import annotations

from codegen.backends.c_common import header_context
from codegen.config import Config
from codegen.fixed.c_kernels import HEADER_NAME, kernel_header
from codegen.fixed.lower import FixedProgram, Op
from codegen.program import StepProgram
from codegen.rendering import render


def _int(value: int) -> str:
    """An integer literal that is valid C for every int32/int64 value."""
    if value == -(2**31):
        return "INT32_MIN"
    if -(2**31) < value < 2**31:
        return str(value)
    return f"INT64_C({value})"


def _scaled(name: str, shift: int) -> str:
    """A word brought to a common format for a comparison: widened, times 2^shift."""
    return name if shift == 0 else f"(int64_t){name} * {_int(1 << shift)}"


def _literal(op: Op) -> str:
    """A constant where it is used: its word, and beside it the value and format it stands
    for, so that a reviewer can check it against the equations."""
    return f"{_int(op.args[0])} /* {op.fmt.to_float(op.args[0]):.9g} in {op.fmt} */"


def _expression(op: Op, rounding: str, saturated: str, literals: dict[str, str]) -> str:
    a = tuple(literals.get(arg, arg) if isinstance(arg, str) else arg for arg in op.args)
    match op.kind:
        case "copy":
            return a[0]
        case "add":  # proven inside the word: plain int32 arithmetic
            return f"{a[0]} + {a[1]}"
        case "neg":
            return f"-{a[0]}"
        case "mul":
            return f"smo_mul({a[0]}, {a[1]}, {a[2]}u, {rounding})"
        case "requant":
            return f"smo_requant({a[0]}, {a[1]}, {rounding})"
        case "abs":
            return f"smo_abs({a[0]})"
        case "sign":
            return f"smo_sign({a[0]}) * {1 << a[1]}"
        case "sqrt":
            return f"smo_sqrt({a[0]}, {a[1]}u, {rounding})"
        case "exp":
            return f"smo_exp({a[0]}, {a[1]}u, {a[2]}u, {rounding})"
        case "ln":
            return f"smo_ln({a[0]}, {a[1]}u)"
        case "power":
            return f"smo_power({a[0]}, {a[1]}u, {a[2]}, {a[3]}u, {rounding})"
        case "select":
            return f"{a[0]} ? {a[1]} : {a[2]}"
        case "cmpc":
            left = a[1] if -(2**31) <= a[2] < 2**31 else f"(int64_t){a[1]}"
            return f"{left} {a[0]} {_int(a[2])}"
        case "cmp":
            common = max(a[2], a[4])
            return f"{_scaled(a[1], common - a[2])} {a[0]} {_scaled(a[3], common - a[4])}"
        case "and":
            return " && ".join(a)
        case "or":
            return " || ".join(a)
        case "not":
            return f"!{a[0]}"
        case "store":
            return (f"smo_store({a[0]}, {a[1]}, {_int(a[2])}, {_int(a[3])}, {rounding}, "
                    f"&status, {saturated})")
        case "clamp":
            return f"smo_clamp({a[0]}, {_int(a[1])}, {_int(a[2])})"
    raise NotImplementedError(f"the q31 C printer has no rule for op {op.kind}")


def _statements(ops: list[Op], rounding: str, saturated: str, literals: dict[str, str]
                ) -> list[str]:
    return [f"const {'int32_t' if op.fmt is not None else 'bool'} {op.target} = "
            f"{_expression(op, rounding, saturated, literals)};"
            for op in ops if op.kind != "const"]


def _literals(ops: list[Op]) -> dict[str, str]:
    return {op.target: _literal(op) for op in ops if op.kind == "const"}


def _reads(ops: list[Op], names: list[str], source: str, results: list[str]) -> list[str]:
    """The inputs or states that the ops or the results (a state kept as it was) read."""
    used = {arg for op in ops for arg in op.args if isinstance(arg, str)} | set(results)
    return [f"const int32_t {n} = {source}->{n};" for n in names if n in used]


def render_q31_target(program: StepProgram, fixed: FixedProgram, config: Config
                      ) -> dict[str, str]:
    """{file name: text} of one estimator in q31, and the kernel header it needs."""
    upper = program.name.upper()
    rounding = fixed.rounding.c_name
    saturated = f"{upper}_STATUS_STATE_SATURATED"
    context = header_context(program, config, "q31", "int32_t", fixed.flags)
    budget = {"output": "out.", "state": "state."}
    format_macros = [
        (f"{upper}_{signal.name.upper()}_FRAC_BITS", str(signal.fmt.frac_bits),
         f"{kind} {signal.name}: {signal.fmt}, range [{signal.interval.low:.6g}, "
         f"{signal.interval.high:.6g}], LSB {signal.fmt.lsb:.3g}, from {signal.source}"
         + (f"; one-step error <= {fixed.step_errors[budget[kind] + signal.name]:.3g}"
            if kind in budget else ""))
        for kind, group in (("input", fixed.inputs), ("output", fixed.outputs),
                            ("state", fixed.states))
        for signal in group
    ]
    input_names = [s.name for s in fixed.inputs]
    state_names = [s.name for s in fixed.states]
    init = _reads(fixed.init_ops, input_names, "first", list(fixed.init_states.values()))
    literals = _literals(fixed.init_ops)
    init += _statements(fixed.init_ops, rounding, saturated, literals)
    init += [f"s->{n} = {literals.get(fixed.init_states[n], fixed.init_states[n])};"
             for n in state_names]
    results = [*fixed.step_outputs.values(), *fixed.step_states.values(),
               *fixed.step_flags.values()]
    step = (_reads(fixed.step_ops, input_names, "in", results)
            + _reads(fixed.step_ops, state_names, "s", results))
    step.append("uint32_t status = 0u;")
    literals = _literals(fixed.step_ops)
    step += _statements(fixed.step_ops, rounding, saturated, literals)
    step += [f"out->{n} = {literals.get(v, v)};" for n, v in fixed.step_outputs.items()]
    step += [f"if ({operand}) {{ status |= {upper}_STATUS_{name}; }}"
             for name, operand in fixed.step_flags.items()]
    step.append("out->status = status;")
    step += [f"s->{n} = {literals.get(fixed.step_states[n], fixed.step_states[n])};"
             for n in state_names]
    source = render("estimator_q31.c.jinja", **context, kernel_header=HEADER_NAME,
                    init_statements=init, step_statements=step)
    header = render("estimator.h.jinja", **context, format_macros=format_macros)
    return {f"{program.name}.h": header, f"{program.name}.c": source, HEADER_NAME: kernel_header()}
