"""The refusal policy of the q31 target: the precision the estimate needs, and the
message that says which keys to change when 32 bits cannot give it."""

from __future__ import annotations

import math

import sympy as sp

from codegen.fixed.program import FixedProgram
from codegen.fixed.steady_state import SteadyBound
from codegen.program import StepProgram

#: The coarsest force output accepted: 1/16 N, sixteen times finer than the 1 N RMS that the
#: q31 estimate is to keep from float64.
FORCE_LSB_LIMIT = 2.0**-4
#: A state that tracks an input (initialised from it, as x1_hat tracks x) must resolve the
#: input's declared range to this many bits, or e = x - x1_hat loses its meaning.
TRACKING_BITS = 20
#: The frictional lag's state, and the share of the force range above which the refusal of a
#: coarse force names the friction bound first (rather than the pressure ranges).
FRICTION_STATE = "fr_f"
FRICTION_SHARE = 0.25
#: The largest steady-state error of the force at a constant load, against float64, as a
#: fraction of the force output's range: what the filter's quantised DC gain and its
#: rounding through the recursion may cost (`steady_state.py`).
STEADY_FRACTION = 1e-3
#: The top differentiator state must resolve its per-step change in the sliding mode
#: (Ts k2 for STA, Ts k_N L for HOSM) to this many bits, or the injection loses its effect.
STEP_CHANGE_BITS = 8


class FormatError(ValueError):
    """A signal cannot be held in 32 bits with the precision it needs: what and what to do."""


def refuse_imprecise(program: StepProgram, fixed: FixedProgram) -> None:
    """Raise FormatError where the formats the envelope gives leave the estimate without the
    precision it needs: a tracking state, the top differentiator state, the force."""
    for name, expr in program.init.results:
        tracked = [s for s in fixed.inputs if sp.Symbol(s.name, real=True) in expr.free_symbols]
        state = next(s for s in fixed.states if s.name == name)
        for source in tracked:
            needed = (source.interval.high - source.interval.low) * 2.0**-TRACKING_BITS
            if state.fmt.lsb > needed:
                raise FormatError(
                    f"{program.name}: state {name} tracks input {source.name} but its range "
                    f"[{state.interval.low:.4g}, {state.interval.high:.4g}] leaves it "
                    f"{state.fmt} (LSB {state.fmt.lsb:.3g}), coarser than {TRACKING_BITS} bits "
                    f"of {source.name}'s declared range (LSB {needed:.3g}); lower the "
                    "differentiator's L or gains, narrow the declared range, or, for a range "
                    "far from 0, measure the stroke from a reference inside it")
    for moving in program.states:
        if moving.step_change is None:
            continue
        signal = next(s for s in fixed.states if s.name == moving.name)
        needed = moving.step_change * 2.0**-STEP_CHANGE_BITS
        if signal.fmt.lsb > needed:
            raise FormatError(
                f"{program.name}: state {moving.name} moves by {moving.step_change:.3g} a step "
                f"in the sliding mode and needs an LSB of {needed:.3g} ({STEP_CHANGE_BITS} "
                f"bits of it), but its range [{signal.interval.low:.4g}, "
                f"{signal.interval.high:.4g}] leaves it {signal.fmt} (LSB {signal.fmt.lsb:.3g})"
                "; narrow the declared [ranges] (v, a, derivatives) or q31.margin")
    force = next(s for s in fixed.outputs if s.name == "force")
    if force.fmt.lsb > FORCE_LSB_LIMIT:
        needed = math.ceil(math.log2(force.interval.magnitude / FORCE_LSB_LIMIT)) + 1
        lag = next((s for s in fixed.states if s.name == FRICTION_STATE), None)
        advice = ("declare narrower pressure [ranges] (p_r, p_l), or a narrower ranges.F")
        if lag is not None and lag.interval.magnitude > FRICTION_SHARE * force.interval.magnitude:
            advice = (f"the friction bound alone is +-{lag.interval.magnitude:.4g} N ({lag.source}"
                      "): lower it (friction.Fs, sigma, alpha or s, a narrower ranges.v, a "
                      f"longer friction.tau), or {advice}")
        raise FormatError(
            f"{program.name}: the force output spans [{force.interval.low:.4g}, "
            f"{force.interval.high:.4g}] N, which needs {needed} bits at an LSB of "
            f"{FORCE_LSB_LIMIT:g} N but gets {force.fmt} (LSB {force.fmt.lsb:g} N) in 32; "
            + advice)


def refuse_unsteady(name: str, fixed: FixedProgram, bound: SteadyBound) -> None:
    """Raise FormatError where the force's filters, as quantised, can settle further from
    float64 at a constant load than STEADY_FRACTION of the force output's range."""
    force = next(s for s in fixed.outputs if s.name == "force")
    full = force.interval.magnitude
    worst = bound.absolute + bound.relative * full
    if worst > STEADY_FRACTION * full:
        gains = ", ".join(f"{f.name}'s DC gain {f.relative:.2g} off float64's and its rounding "
                          f"amplified {f.amplification:.3g} times" for f in bound.filters)
        raise FormatError(
            f"{name}: at a constant load the q31 force can settle up to {worst:.3g} N from "
            f"float64 ({gains}), more than {STEADY_FRACTION:.1%} of its range "
            f"{full:.4g} N: the filter's poles are too close to z = 1 for 32-bit words at "
            "this sampling rate (the rounding grows as 1 / (1 + a1 + ... + an), about fs^2 "
            "for a second order); allowed: a lower sampling.fs, a filter cut-off nearer the "
            "sampling rate, or a float target")
