"""The two load-force estimators of the paper, assembled from the blocks.

STA (eqs. 8-10, 15-17, 23): F = u - f(x2) - m G[k2 sign(e)].
HOSM (eqs. 24-29):          F = G[u - f(z2) - m z3].
Both start by clamping the inputs to their declared ranges (a status bit says so).
"""

from __future__ import annotations

import sympy as sp

from codegen.config import Config
from codegen.model.blocks import INPUT_NAMES, Block, StatusFlag, StepModel, signal
from codegen.model.differentiators import levant, super_twisting
from codegen.model.friction import FrictionLaw, MotionBounds, PaperFriction
from codegen.model.lowpass import lowpass
from codegen.model.plant import hydraulic_force, load_force


def _clamp(value: sp.Expr, low: float, high: float) -> sp.Expr:
    return sp.Piecewise((sp.Float(low), value < low), (sp.Float(high), value > high), (value, True))


def _conditioned_inputs(config: Config) -> tuple[Block, list[sp.Expr], StatusFlag]:
    """Inputs clamped to `[ranges]`, the clamped expressions, and the flag that reports it."""
    blk = Block()
    raw = [signal(name) for name in INPUT_NAMES]
    bounds = [getattr(config.ranges, name) for name in INPUT_NAMES]
    clamped = [
        blk.define(f"{name}_in", _clamp(symbol, *bound))
        for name, symbol, bound in zip(INPUT_NAMES, raw, bounds, strict=True)
    ]
    outside = sp.Or(*(sp.Or(sym < lo, sym > hi) for sym, (lo, hi) in zip(raw, bounds, strict=True)))
    flag = StatusFlag("INPUT_CLAMPED", outside, "an input was outside its declared range and "
                      "was clamped to it")
    first_x = _clamp(raw[0], *bounds[0])
    return blk, [first_x, *clamped], flag


def _envelope(config: Config, states: int) -> list[tuple[float, float]]:
    """The declared envelope of x and its derivatives, one per differentiator state."""
    return [config.ranges.derivative(k) for k in range(states)]


def _motion(differentiator: Block) -> MotionBounds:
    """What the differentiator's bounds say about the velocity estimate that drives the
    friction: its range, and the travel of its integral, the position estimate's range."""
    position, velocity = (s.bound for s in differentiator.states[:2])
    return MotionBounds(velocity=velocity, travel=position[1] - position[0])


def _plant_parameters(blk: Block, config: Config) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
    plant = config.plant
    return blk.parameter("m", plant.m), blk.parameter("A", plant.A), blk.parameter("n", plant.n)


def sta_estimator(config: Config, friction: FrictionLaw | None = None) -> StepModel:
    """The STA estimator with equivalent output injection and the low-pass G
    (docs/semantics.md section 6)."""
    friction = friction or PaperFriction(config.friction)
    model = Block()
    inputs, (x_first, x, p_r, p_l), clamped = _conditioned_inputs(config)
    model.include(inputs)
    m, A, n = _plant_parameters(model, config)
    sta = super_twisting(x, x_first, config.sta.k1, config.sta.k2, config.Ts,
                         _envelope(config, 2), config.q31.margin)
    model.include(sta)
    u = model.define("u", hydraulic_force(A, n, p_r, p_l))
    velocity = model.define("v_hat", sta.outputs["velocity"])
    fr = friction.block(velocity, config.Ts, _motion(sta))
    model.include(fr)
    f = model.define("f_hat", fr.outputs["friction"])
    chi = lowpass(config.filter, config.Ts, "chi_bar", sta.outputs["injection"])
    model.steps.append(chi)
    return _finish(
        config, config.sta.name, model, clamped,
        outputs={"force": load_force(u, f, m, chi.output), "velocity": velocity,
                 "acceleration": chi.output, "friction": f},
        description="STA load-force estimator with equivalent output injection "
                    "(Ruderman, Fridman, Pasolli 2019, eqs. 8-10, 15-17, 23)",
    )


def hosm_estimator(config: Config, friction: FrictionLaw | None = None) -> StepModel:
    """The HOSM estimator of order N with the filtered load estimate of eq. (29)."""
    friction = friction or PaperFriction(config.friction)
    hc = config.hosm
    model = Block()
    inputs, (x_first, x, p_r, p_l), clamped = _conditioned_inputs(config)
    model.include(inputs)
    m, A, n = _plant_parameters(model, config)
    diff = levant(x, x_first, hc.order, hc.L, hc.gains, config.Ts, hc.discretisation,
                  _envelope(config, hc.order), config.q31.margin)
    model.include(diff)
    u = model.define("u", hydraulic_force(A, n, p_r, p_l))
    velocity = model.define("v_hat", diff.outputs["velocity"])
    acceleration = model.define("a_hat", diff.outputs["acceleration"])
    fr = friction.block(velocity, config.Ts, _motion(diff))
    model.include(fr)
    f = model.define("f_hat", fr.outputs["friction"])
    force = lowpass(config.filter, config.Ts, "force_bar", load_force(u, f, m, acceleration))
    model.steps.append(force)
    return _finish(
        config, hc.name, model, clamped,
        outputs={"force": force.output, "velocity": velocity, "acceleration": acceleration,
                 "friction": f},
        description=f"HOSM load-force estimator, Levant differentiator with N = {hc.order} "
                    f"states, {hc.discretisation} (Ruderman, Fridman, Pasolli 2019, eqs. 24-29)",
    )


def _finish(config: Config, name: str, model: Block, clamped: StatusFlag,
            outputs: dict[str, sp.Expr], description: str) -> StepModel:
    return StepModel(
        name=name,
        inputs=tuple(signal(n) for n in INPUT_NAMES),
        states=model.states,
        steps=model.steps,
        updates=model.updates,
        outputs=outputs,
        flags=[clamped],
        parameters=model.parameters,
        description=description,
        input_ranges={n: getattr(config.ranges, n) for n in INPUT_NAMES},
    )


def build_models(config: Config, which: str = "all",
                 friction: FrictionLaw | None = None) -> list[StepModel]:
    """The estimators selected by `which` ("sta", "hosm" or "all"), in that order."""
    builders = {"sta": sta_estimator, "hosm": hosm_estimator}
    chosen = list(builders) if which == "all" else [which]
    return [builders[key](config, friction) for key in chosen]
