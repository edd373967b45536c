"""The q31 lowering of a step program: init and step lowered (`lower_section.py`), their
results stored into the interface's formats, then tidied (a named signal's op carries its
name, unused ops are dropped) and checked against the refusal policy (`refusal.py`).

The C printer (`targets/q31/backend.py`) and the Python integer model (`integer_model.py`) both
execute the result, each reading the kinds' records in `ops.py`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import sympy as sp

from codegen.fixed.analysis import DerivedRange
from codegen.fixed.format_choice import tightest_format
from codegen.fixed.formats import QFormat, Rounding
from codegen.fixed.intervals import Interval, UnboundedError, UnsupportedError
from codegen.fixed.lower_section import Lowering
from codegen.fixed.lowering_cache import reused
from codegen.fixed.ops import KINDS, Op, Operand, UnaryArgs
from codegen.fixed.program import FixedProgram, Signal
from codegen.fixed.refusal import FormatError, refuse_imprecise, refuse_unsteady
from codegen.fixed.steady_state import NonlinearPathError, steady_bound
from codegen.model.blocks import StatusBit, saturated_bit
from codegen.program import StepProgram

__all__ = ["FixedProgram", "FormatError", "Op", "Signal", "lower_program"]


def lower_program(program: StepProgram, rounding: Rounding, inputs: dict[str, Interval],
                  states: Mapping[str, DerivedRange],
                  outputs: Mapping[str, DerivedRange] | None = None,
                  input_formats: Mapping[str, QFormat] | None = None) -> FixedProgram:
    """Lower `program` with the given input intervals and derived state ranges; an output
    given a range in `outputs` is held inside it like a state. An input given a format in
    `input_formats` takes its words in it (a sensor's raw count: s32.0), else in the format
    its interval needs.

    Raises FormatError when a signal cannot be held with the precision it needs."""
    return reused(_lowered, program, rounding, inputs, dict(states), dict(outputs or {}),
                  dict(input_formats or {}))


def _lowered(program: StepProgram, rounding: Rounding, inputs: dict[str, Interval],
             states: dict[str, DerivedRange], outputs: dict[str, DerivedRange],
             input_formats: dict[str, QFormat]) -> FixedProgram:
    try:
        fixed = _lower_program(program, rounding, inputs, states, outputs, input_formats)
    except UnsupportedError as err:
        raise FormatError(
            f"{program.name}: the q31 target cannot compute this in fixed point ({err}); it "
            "has sqrt, exp, log and powers whose exponents are integers or fractions with a "
            "denominator up to 8: choose values that give such exponents (friction.delta = "
            "1.5, say) or use a float target") from None
    except UnboundedError as err:
        raise FormatError(f"{program.name}: range analysis cannot bound a signal: {err}; "
                          "narrow the declared [ranges]") from None
    refuse_imprecise(program, fixed)
    try:
        bound = steady_bound(program, fixed)
    except NonlinearPathError as err:
        raise FormatError(f"{program.name}: the force's filter cannot be bounded at a constant "
                          f"load ({err}); use a float target") from None
    if bound is not None:
        fixed.steady_force = (bound.absolute, bound.relative)
        refuse_unsteady(program.name, fixed, bound)
    return fixed


def _lower_program(program: StepProgram, rounding: Rounding, inputs: dict[str, Interval],
                   states: Mapping[str, DerivedRange], outputs: Mapping[str, DerivedRange],
                   input_formats: Mapping[str, QFormat]) -> FixedProgram:
    def signal(name: str, interval: Interval, source: str) -> Signal:
        return Signal(name, tightest_format(interval), interval, source)

    input_signals = [signal(n, inputs[n], "declared range") if n not in input_formats
                     else Signal(n, input_formats[n], inputs[n], "the sensor's raw count, "
                                 "its declared range's counts")
                     for n in program.inputs]
    state_signals = [signal(s.name, states[s.name].interval, states[s.name].source)
                     for s in program.states]
    fixed = FixedProgram(program.name, rounding, input_signals, state_signals, [],
                         [f.status for f in program.flags])
    fixed.flags.append(StatusBit("STATE_SATURATED", saturated_bit(program.flags),
                                 "a state (or the force estimate) left the range derived from "
                                 "the declared envelope and was held at its bound"))
    # Inputs and states start from float64 values quantised to nearest: 1/2 LSB. An input
    # word can be anything (the step clamps it first); a state is inside its range.
    base = {sp.Symbol(s.name, real=True):
            Operand(s.name, s.fmt, s.interval, s.fmt.lsb / 2,
                    reach=Interval(s.fmt.min_value, s.fmt.max_value) if s in input_signals
                    else None)
            for s in [*input_signals, *state_signals]}

    init = Lowering(rounding, {k: v for k, v in base.items() if k.name in program.inputs},
                    program.init)
    for symbol, expr in program.init.temporaries:
        init.env[symbol] = init.lower(expr, target=symbol.name)
    for name, expr in program.init.results:
        state = next(s for s in state_signals if s.name == name)
        init.context = f"{program.name}, initial value of state {name}"
        value = init.hold(init.lower(expr), state)
        fixed.init_states[name] = value.name
    fixed.init_ops = _live(init.ops, set(fixed.init_states.values()))
    fixed.init_constants = init.constants_of(fixed.init_ops)

    step = Lowering(rounding, base, program.step)
    step.definitions = dict(program.step.temporaries)
    for symbol, expr in program.step.temporaries:
        step.context = f"{program.name}, signal {symbol.name}"
        operand = step.lower(expr, target=symbol.name)
        step.env[symbol] = operand
        if operand.fmt is not None:
            fixed.temporaries.append(Signal(symbol.name, operand.fmt, operand.interval,
                                            "interval analysis"))
    for name, expr in program.results("out"):
        step.context = f"{program.name}, output {name}"
        operand = step.lower(expr)
        interval = operand.interval
        out_signal = next((s for s in state_signals if s.name == getattr(expr, "name", "")),
                          None)
        declared = outputs.get(name)
        if out_signal:
            fixed.outputs.append(Signal(name, out_signal.fmt, interval, f"state {out_signal.name}"))
            final = step.to_format(operand, out_signal.fmt)
        elif declared and not (declared.interval.low <= interval.low
                               and interval.high <= declared.interval.high):
            held = signal(name, declared.interval, declared.source)
            fixed.outputs.append(held)
            final = step.store(operand, held)
        else:
            fmt = tightest_format(interval)
            fixed.outputs.append(Signal(name, fmt, interval, "interval analysis"))
            final = step.to_format(operand, fmt)
        fixed.step_outputs[name] = final.name
        fixed.step_errors[f"out.{name}"] = final.error
    for name, expr in program.results("flag"):
        fixed.step_flags[name] = step.lower(expr).name
    for name, expr in program.results("state"):
        state = next(s for s in state_signals if s.name == name)
        step.context = f"{program.name}, next value of state {name}"
        stored = step.store(step.lower(expr), state)
        fixed.step_states[name] = stored.name
        fixed.step_errors[f"state.{name}"] = stored.error
    results = {*fixed.step_outputs.values(), *fixed.step_states.values(),
               *fixed.step_flags.values()}
    live_ops = _live(step.ops, results)
    fixed.step_ops, renamed = _named(live_ops, results)
    fixed.step_constants = {renamed.get(name, name): constant
                            for name, constant in step.constants_of(live_ops).items()}
    live = {op.target for op in fixed.step_ops}
    fixed.decisions = [replace(d, operand=renamed.get(d.operand, d.operand))
                       for d in step.decisions if renamed.get(d.operand, d.operand) in live]
    return fixed


def _named(ops: list[Op], protected: set[str]) -> tuple[list[Op], dict[str, str]]:
    """The ops with each named signal's own op carrying its name (`e = x_in - x1_hat`
    rather than `q17 = ...; e = q17`): a copy of an op that nothing else reads is dropped
    and the op renamed. `protected` names (inputs, states, results) are never renamed."""
    readers: dict[str, int] = {}
    for op in ops:
        for arg in op.args.names:
            readers[arg] = readers.get(arg, 0) + 1
    producers = {op.target for op in ops}
    copies = [(op.args_as(UnaryArgs).x, op.target) for op in ops if op.kind == "copy"]
    renamed = {source: target for source, target in copies
               if source in producers and source not in protected
               and readers.get(source) == 1}
    out = []
    for op in ops:
        if op.kind == "copy" and op.args_as(UnaryArgs).x in renamed:
            continue
        out.append(replace(op, target=renamed.get(op.target, op.target),
                           args=op.args.renamed(renamed)))
    return out, renamed


def _live(ops: list[Op], results: set[str]) -> list[Op]:
    """The ops that a result depends on, and every store (it may set STATE_SATURATED): what
    a fused product or a proven state leaves unused is not computed."""
    needed = set(results)
    kept = []
    for op in reversed(ops):
        if op.target in needed or KINDS[op.kind].sets_status:
            kept.append(op)
            needed.update(op.args.names)
    return kept[::-1]
