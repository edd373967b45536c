"""From a model to a step program: filters to direct form I, constant folding, rational powers
to roots, aliases inlined, dead signals dropped, common subexpression elimination.

The model's named signals (e, sg, u, fr_z, ...) stay named temporaries, so the printed code
reads like the paper; what they share is found by CSE. This is the only place where a model
becomes code; the C printers (and the coming fixed-point lowering) start from its result.
"""

from __future__ import annotations

import sympy as sp

from codegen.model.blocks import Definition, LinearFilter, State, StepModel, signal
from codegen.program.ir import ProgramFilter, ProgramFlag, ProgramState, Section, StepProgram
from codegen.program.powers import lower_powers


def direct_form_one(
    filt: LinearFilter, w: sp.Symbol
) -> tuple[list[State], sp.Expr, dict[sp.Symbol, sp.Expr]]:
    """y = b0 w + sum b_k w_k - sum a_k y_k, with states w_k, y_k (zero initially)."""
    n = filt.order
    w_names, y_names = filt.state_names()
    ws, ys = [signal(name) for name in w_names], [signal(name) for name in y_names]
    states = [State(sym, sp.Integer(0), f"{filt.name} filter input, {k} step(s) back")
              for k, sym in enumerate(ws, 1)]
    states += [State(sym, sp.Integer(0), f"{filt.name} filter output, {k} step(s) back")
               for k, sym in enumerate(ys, 1)]
    b = [sp.Float(c) for c in filt.b]
    a = [sp.Float(c) for c in filt.a]
    y = b[0] * w + sum(b[k] * ws[k - 1] - a[k] * ys[k - 1] for k in range(1, n + 1))
    updates = {ws[0]: w, ys[0]: filt.output}
    for k in range(1, n):
        updates[ws[k]] = ws[k - 1]
        updates[ys[k]] = ys[k - 1]
    return states, y, updates


def _section(named: list[tuple[sp.Symbol, sp.Basic]], results: list[tuple[str, sp.Basic]],
             prefix: str) -> Section:
    """Inline aliases, drop unused signals, run CSE and order every temporary before its use."""
    aliases: dict[sp.Symbol, sp.Basic] = {}
    kept: list[tuple[sp.Symbol, sp.Basic]] = []
    for sym, expr in named:
        expr = expr.xreplace(aliases)
        if expr.is_Symbol or expr.is_Number:
            aliases[sym] = expr
        else:
            kept.append((sym, expr))
    results = [(name, expr.xreplace(aliases)) for name, expr in results]

    defined = dict(kept)
    used: set[sp.Symbol] = set()
    pending = [s for _, e in results for s in e.free_symbols]
    while pending:
        sym = pending.pop()
        if sym in defined and sym not in used:
            used.add(sym)
            pending.extend(defined[sym].free_symbols)
    kept = [(s, e) for s, e in kept if s in used]

    exprs = [e for _, e in kept] + [e for _, e in results]
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(prefix, real=True))
    assignments = dict(replacements)
    assignments.update({s: e for (s, _), e in zip(kept, reduced, strict=False)})
    final_results = tuple(
        (name, e) for (name, _), e in zip(results, reduced[len(kept):], strict=True)
    )

    ordered: list[tuple[sp.Symbol, sp.Basic]] = []
    emitted: set[sp.Symbol] = set()

    def emit(sym: sp.Symbol) -> None:
        if sym in emitted or sym not in assignments:
            return
        emitted.add(sym)
        for dep in sorted(assignments[sym].free_symbols, key=lambda s: s.name):
            emit(dep)
        ordered.append((sym, assignments[sym]))

    for sym, _ in kept:
        emit(sym)
    for _, expr in final_results:
        for dep in sorted(expr.free_symbols, key=lambda s: s.name):
            emit(dep)
    return Section(tuple(ordered), final_results)


def build_program(model: StepModel) -> StepProgram:
    """Lower a model to its step program."""
    constants = {sym: sp.Float(value) for sym, value in model.parameters.items()}

    def fold(expr: sp.Basic) -> sp.Basic:
        return lower_powers(sp.sympify(expr).xreplace(constants))

    states = list(model.states)
    updates = dict(model.updates)
    named: list[tuple[sp.Symbol, sp.Basic]] = []
    for step in model.steps:
        if isinstance(step, Definition):
            named.append((step.symbol, fold(step.expr)))
        else:
            w = signal(f"{step.name}_in")
            filter_states, y, filter_updates = direct_form_one(step, w)
            named += [(w, fold(step.input)), (step.output, y)]
            states += filter_states
            updates.update(filter_updates)

    flags = tuple(ProgramFlag(f.name, bit, fold(f.condition), f.meaning)
                  for bit, f in enumerate(model.flags))
    step_results = [(f"out.{name}", fold(expr)) for name, expr in model.outputs.items()]
    step_results += [(f"flag.{f.name}", f.condition) for f in flags]
    step_results += [(f"state.{s.symbol.name}", fold(updates[s.symbol])) for s in states]
    init_results = [(s.symbol.name, fold(s.initial)) for s in states]

    return StepProgram(
        name=model.name,
        description=model.description,
        inputs=tuple(sym.name for sym in model.inputs),
        outputs=tuple(model.outputs),
        states=tuple(ProgramState(s.symbol.name, s.meaning, s.bound, s.bound_source,
                                  s.step_change)
                     for s in states),
        flags=flags,
        init=_section([], init_results, "i"),
        step=_section(named, step_results, "t"),
        parameters=tuple((sym.name, value) for sym, value in model.parameters.items()),
        filters=tuple(f.describe() for f in model.filters),
        linear_filters=tuple(ProgramFilter(f.name, *map(tuple, f.state_names()), f.l1_gain())
                             for f in model.filters),
    )
