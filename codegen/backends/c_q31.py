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


def _expression(op: Op, rounding: str, saturated: str) -> str:
    a = op.args
    match op.kind:
        case "const":
            return _int(a[0])
        case "copy":
            return a[0]
        case "add":
            return f"smo_add({a[0]}, {a[1]})"
        case "neg":
            return f"smo_neg({a[0]})"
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


def _statements(ops: list[Op], rounding: str, saturated: str) -> list[str]:
    return [f"const {'int32_t' if op.fmt is not None else 'bool'} {op.target} = "
            f"{_expression(op, rounding, saturated)};" for op in ops]


def _reads(ops: list[Op], names: list[str], source: str) -> list[str]:
    used = {arg for op in ops for arg in op.args if isinstance(arg, str)}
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
    init = _reads(fixed.init_ops, input_names, "first")
    init += _statements(fixed.init_ops, rounding, saturated)
    init += [f"s->{n} = {fixed.init_states[n]};" for n in state_names]
    step = _reads(fixed.step_ops, input_names, "in") + _reads(fixed.step_ops, state_names, "s")
    step.append("uint32_t status = 0u;")
    step += _statements(fixed.step_ops, rounding, saturated)
    step += [f"out->{n} = {fixed.step_outputs[n]};" for n in fixed.step_outputs]
    step += [f"if ({operand}) {{ status |= {upper}_STATUS_{name}; }}"
             for name, operand in fixed.step_flags.items()]
    step.append("out->status = status;")
    step += [f"s->{n} = {fixed.step_states[n]};" for n in state_names]
    source = render("estimator_q31.c.jinja", **context, kernel_header=HEADER_NAME,
                    init_statements=init, step_statements=step)
    header = render("estimator.h.jinja", **context, format_macros=format_macros)
    return {f"{program.name}.h": header, f"{program.name}.c": source, HEADER_NAME: kernel_header()}
