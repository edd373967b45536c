"""The float64 and float32 C targets: the step program printed into the SPEC.md section 5 API."""

from __future__ import annotations

import sympy as sp

from codegen.backends.c_common import header_context
from codegen.config import Config
from codegen.printers.c_float import FLOAT32, FLOAT64, FloatCPrinter, FloatType
from codegen.program import Section, StepProgram
from codegen.rendering import render

FLOAT_TYPES = {"float64": FLOAT64, "float32": FLOAT32}


def _is_boolean(expr: sp.Basic) -> bool:
    return isinstance(expr, sp.logic.boolalg.Boolean) and not expr.is_Symbol


def _locals(section: Section, names: tuple[str, ...], source: str, c_type: str) -> list[str]:
    """`const T name = source->name;` for every input or state the section reads."""
    used = {s.name for _, e in section.temporaries for s in e.free_symbols}
    used |= {s.name for _, e in section.results for s in e.free_symbols}
    return [f"const {c_type} {n} = {source}->{n};" for n in names if n in used]


def _temporaries(printer: FloatCPrinter, section: Section, c_type: str) -> list[str]:
    lines = []
    for symbol, expr in section.temporaries:
        kind = "bool" if _is_boolean(expr) else c_type
        lines.append(f"const {kind} {symbol.name} = {printer.doprint(expr)};")
    return lines


def step_statements(printer: FloatCPrinter, program: StepProgram, c_type: str) -> list[str]:
    state_names = tuple(s.name for s in program.states)
    lines = _locals(program.step, program.inputs, "in", c_type)
    lines += _locals(program.step, state_names, "s", c_type)
    lines += _temporaries(printer, program.step, c_type)
    lines += [f"out->{name} = {printer.doprint(e)};" for name, e in program.results("out")]
    upper = program.name.upper()
    bits = [f"({printer.doprint(e)} ? {upper}_STATUS_{name} : 0u)"
            for name, e in program.results("flag")]
    lines.append(f"out->status = {' | '.join(bits) if bits else '0u'};")
    lines += [f"s->{name} = {printer.doprint(e)};" for name, e in program.results("state")]
    return lines


def init_statements(printer: FloatCPrinter, program: StepProgram, c_type: str) -> list[str]:
    lines = _locals(program.init, program.inputs, "first", c_type)
    lines += _temporaries(printer, program.init, c_type)
    lines += [f"s->{name} = {printer.doprint(e)};" for name, e in program.init.results]
    return lines


def render_float_target(program: StepProgram, config: Config, target: str) -> dict[str, str]:
    """{file name: text} for one estimator in one float target."""
    ftype: FloatType = FLOAT_TYPES[target]
    printer = FloatCPrinter(ftype, helper_prefix=f"{program.name}_")
    context = header_context(program, config, target, ftype.c_name)
    step = step_statements(printer, program, ftype.c_name)
    init = init_statements(printer, program, ftype.c_name)
    source = render(
        "estimator_float.c.jinja",
        **context,
        includes=["<math.h>"] if printer.libm_used else [],
        source_notes=([f"libm functions used: {', '.join(sorted(printer.libm_used))}."]
                      if printer.libm_used else []),
        helpers=printer.helper_definitions(),
        init_statements=init,
        step_statements=step,
    )
    header = render("estimator.h.jinja", **context, format_macros=[])
    return {f"{program.name}.h": header, f"{program.name}.c": source}
