"""The two load-force estimators of the paper, assembled from the blocks.

STA (eqs. 8-10, 15-17, 23): F = u - f(x2) - m G[k2 sign(e)].
HOSM (eqs. 24-29):          F = G[u - f(z2) - m z3], or with hosm.filter = "inertia"
                            F = u - f(z2) - m G[z3] (u optionally through its own low-pass).
Both start by clamping the inputs to their declared ranges (a status bit says so). With
friction.standstill = "hold", the friction law is driven through the standstill rule (the
velocity band and the rest detector on the measured stroke).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import replace

import sympy as sp

from codegen.config import Config, FilterConfig, pressure_cutoff
from codegen.errors import UserError
from codegen.model.blocks import (
    INPUT_NAMES,
    Block,
    Definition,
    LinearFilter,
    StatusFlag,
    StepModel,
    signal,
)
from codegen.model.butterworth import butterworth
from codegen.model.convergence import convergence_flag, error_bound, filter_memory
from codegen.model.counts import hydraulic_force_of_counts, in_count_units
from codegen.model.differentiators import (
    levant,
    levant_velocity_step,
    sta_velocity_step,
    super_twisting,
)
from codegen.model.friction import (
    STROKE_SMOOTHING,
    FrictionLaw,
    MotionBounds,
    PaperFriction,
    RestDetector,
    Standstill,
    smoothed_error,
)
from codegen.model.lowpass_filter import lowpass
from codegen.model.plant import hydraulic_force, load_force


@functools.lru_cache(maxsize=64)
def _clamp(value: sp.Expr, low: float, high: float) -> sp.Expr:
    """value clamped to [low, high]; cached, since building a Piecewise is sympy's slow part
    and every model of one machine clamps the same inputs."""
    return sp.Piecewise((sp.Float(low), value < low), (sp.Float(high), value > high), (value, True))


def _conditioned_inputs(config: Config) -> tuple[Block, list[sp.Expr], StatusFlag]:
    """Inputs clamped to `[ranges]`, the clamped expressions, and the flag that reports it."""
    blk = Block(section="inputs")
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


def _hydraulic_force(blk: Block, config: Config, A: sp.Expr, n: sp.Expr, p_r: sp.Expr,
                     p_l: sp.Expr) -> sp.Expr:
    """u of the clamped pressures: values in SI, or counts through the sensors' maps."""
    if config.sensors.counts:
        maps = (config.sensors.map_of("p_r"), config.sensors.map_of("p_l"))
        return hydraulic_force_of_counts(blk, A, n, maps, p_r, p_l)
    return hydraulic_force(A, n, p_r, p_l)


def _envelope(config: Config, states: int) -> list[tuple[float, float]]:
    """The declared envelope of x and its derivatives, one per differentiator state."""
    return [config.ranges.derivative(k) for k in range(states)]


def _motion(differentiator: Block, config: Config) -> MotionBounds:
    """What the differentiator's bounds say about the velocity estimate that drives the
    friction: its range, and the travel of its integral, the position estimate's range;
    and the declared stroke, the range of the measured x."""
    position, velocity = (s.bound for s in differentiator.states[:2])
    if position is None or velocity is None:
        raise ValueError("the differentiator's states have no bounds (no envelope given)")
    return MotionBounds(velocity=velocity, travel=position[1] - position[0],
                        stroke=config.ranges.x)


#: The derived standstill band in velocity steps of the estimator at rest: STA's estimate
#: stays on its lattice within 2 steps, so 2.5 is half way to the next point; HOSM's
#: chatters by up to 3.5 of its steps on the project's scenarios (bench, standstill), and 5
#: leaves room.
BAND_STEPS = {"sta": 2.5, "hosm": 5.0}


def stroke_error_width(config: Config) -> float:
    """eps, the width of the stroke sensor's reading error: sqrt(12) times its RMS (noise and
    quantisation), the width of a uniform error of that RMS; one step for a noiseless
    quantiser."""
    return math.sqrt(12.0) * config.sensors.x_error


def standstill_band(config: Config, estimator: str) -> float:
    """friction.standstill_band, else the derived band of `estimator` ("sta" or "hosm"): a
    few of the velocity estimate's steps at rest, at most the Stribeck velocity V
    (docs/beyond_the_paper.md, "The load at standstill"). Inside the band the Stribeck level
    is Fs, which a band beyond V holds on real motion (STA at 500 Hz: 17 mm/s); the rest
    detector sees rest there."""
    if config.standstill.band is not None:
        return config.standstill.band
    if estimator == "sta":
        step = sta_velocity_step(config.sta.k2, config.Ts)
    else:
        hc = config.hosm
        step = levant_velocity_step(hc.order, hc.L, hc.gains, config.Ts,
                                    stroke_error_width(config))
    return min(BAND_STEPS[estimator] * step, config.friction.V)


#: The rest travel over the RMS of the stroke reading's error left in x_bar: the range (peak
#: to peak) of 10^4 samples of Gaussian noise, white or through the detector's low-pass (a
#: 5 s hold at 2 kHz), exceeds 10 RMS about once in 10^4 holds, of 10^5 samples once in 200.
#: A quantised reading with noise of a quarter step spans at most 3 steps over a long hold,
#: against a travel of 3.8, and about 1.25 through the low-pass, against 1.44.
REST_TRAVEL_RMS = 10.0
#: The shortest rest window, samples: one quiet sample is no rest (at 500 Hz the band's
#: window is 1 sample, and 2 measured better on creep and after the strokes; bench, unseen).
REST_WINDOW_MIN = 2
#: A stroke sensor is coarse where the unsmoothed travel, REST_TRAVEL_RMS times its reading
#: error, covers more than this share of the presliding distance 1/s: the friction swings
#: through z0(0.01) = 5.6 % of its presliding before the detector can see a turn. There the
#: low-pass (STROKE_SMOOTHING) shortens the travel, and the window is REST_WINDOW_BANDS long;
#: on a finer sensor the low-pass's lag of 3 samples costs more than the travel it saves, and
#: the window the band's own (`smo-codegen bench`, section standstill_sensors: on the press
#: of examples/press 14 bits and coarser move better with both, 16 and finer without).
COARSE_PRESLIDING = 0.01
#: The rest window of a coarse stroke sensor over the time in which the finer band covers
#: the travel: only motion slower than a third of the band is taken for rest. A reversal that
#: decelerates at a stays within the travel c of its turning point for 2 sqrt(2 c / a), longer
#: than c / b where c is wide, and a rest seen there holds the friction machine while the true
#: friction swings through its presliding.
REST_WINDOW_BANDS = 3.0


def coarse_stroke(config: Config) -> bool:
    """Whether the stroke sensor of [sensors] is coarse for the friction law
    (COARSE_PRESLIDING)."""
    presliding = config.friction.s * REST_TRAVEL_RMS * config.sensors.x_error
    return presliding > COARSE_PRESLIDING


def stroke_smoothing(config: Config) -> float:
    """The weight r of the rest detector's low-pass x_bar += r (x - x_bar): STROKE_SMOOTHING
    on a coarse stroke sensor, else 1 (x_bar = x)."""
    return STROKE_SMOOTHING if coarse_stroke(config) else 1.0


def rest_travel(config: Config) -> float:
    """friction.standstill_travel, else REST_TRAVEL_RMS times the RMS of the stroke
    reading's error (noise and quantisation) left in x_bar: more than x_bar spans at rest
    over a long hold, so that the sensor never moves the resting piston nor turns it. (A
    noiseless quantiser's reading does not move at rest; its travel of 10 / sqrt(12) = 2.9
    steps, or 1.09 through the low-pass, exceeds the one step it can flip.)"""
    if config.standstill.travel is not None:
        return config.standstill.travel
    return REST_TRAVEL_RMS * smoothed_error(config.sensors.x_error, stroke_smoothing(config))


def rest_detector(config: Config) -> RestDetector:
    """The rest detector of standstill = "hold" (docs/beyond_the_paper.md): the travel
    `rest_travel`, the low-pass `stroke_smoothing`, and the window the samples in which a
    speed of the finer band of the two estimators covers the travel, so that motion faster
    than that band is never taken for rest (REST_WINDOW_BANDS times as many on a coarse
    stroke sensor: motion faster than a third of it)."""
    travel = rest_travel(config)
    band = min(standstill_band(config, "sta"), standstill_band(config, "hosm"))
    bands = REST_WINDOW_BANDS if coarse_stroke(config) else 1.0
    window = max(REST_WINDOW_MIN, math.ceil(bands * travel / (band * config.Ts)))
    return RestDetector(travel, window, stroke_smoothing(config))


def _default_friction(config: Config, estimator: str) -> PaperFriction:
    """The paper's friction law, through the standstill rule the configuration selects."""
    if config.standstill.mode == "paper":
        return PaperFriction(config.friction)
    rule = Standstill(config.standstill.mode, standstill_band(config, estimator),
                      rest_detector(config))
    return PaperFriction(config.friction, standstill=rule)


def _plant_parameters(blk: Block, config: Config) -> tuple[sp.Symbol, sp.Symbol, sp.Symbol]:
    plant = config.plant
    return blk.parameter("m", plant.m), blk.parameter("A", plant.A), blk.parameter("n", plant.n)


def sta_estimator(config: Config, friction: FrictionLaw | None = None) -> StepModel:
    """The STA estimator with equivalent output injection and the low-pass G
    (docs/semantics.md section 6)."""
    config = in_count_units(config)
    friction = friction or _default_friction(config, "sta")
    model = Block()
    inputs, (x_first, x, p_r, p_l), clamped = _conditioned_inputs(config)
    model.include(inputs)
    m, A, n = _plant_parameters(model, config)
    sta = super_twisting(x, x_first, config.sta.k1, config.sta.k2, config.Ts,
                         _envelope(config, 2), config.q31.margin)
    model.include(sta)
    u = model.define("u", _hydraulic_force(model, config, A, n, p_r, p_l), "hydraulic")
    velocity = model.define("v_hat", sta.outputs["velocity"], "sta")
    fr = friction.block(velocity, config.Ts, _motion(sta, config), sta.outputs["position"], x)
    model.include(fr, "friction")
    f = model.define("f_hat", fr.outputs["friction"], "friction")
    chi = lowpass(config.filter, config.Ts, "chi_bar", sta.outputs["injection"])
    model.steps.append(chi)
    return _finish(
        config, config.sta.name, model, clamped,
        outputs={"force": load_force(u, f, m, chi.output), "velocity": velocity,
                 "acceleration": chi.output, "friction": f},
        description="STA load-force estimator with equivalent output injection "
                    "(Ruderman, Fridman, Pasolli 2019, eqs. 8-10, 15-17, 23)",
        estimator="sta", output_section="sta_force",
    )


def hosm_estimator(config: Config, friction: FrictionLaw | None = None) -> StepModel:
    """The HOSM estimator of order N with the filtered load estimate of eq. (29), or with G
    on the inertial term alone (hosm.filter = "inertia")."""
    config = in_count_units(config)
    friction = friction or _default_friction(config, "hosm")
    hc = config.hosm
    model = Block()
    inputs, (x_first, x, p_r, p_l), clamped = _conditioned_inputs(config)
    model.include(inputs)
    m, A, n = _plant_parameters(model, config)
    diff = levant(x, x_first, hc.order, hc.L, hc.gains, config.Ts, hc.discretisation,
                  _envelope(config, hc.order), config.q31.margin)
    model.include(diff)
    u = model.define("u", _hydraulic_force(model, config, A, n, p_r, p_l), "hydraulic")
    velocity = model.define("v_hat", diff.outputs["velocity"], "levant")
    acceleration = model.define("a_hat", diff.outputs["acceleration"], "levant")
    fr = friction.block(velocity, config.Ts, _motion(diff, config), diff.outputs["position"],
                        x)
    model.include(fr, "friction")
    f = model.define("f_hat", fr.outputs["friction"], "friction")
    if hc.filter == "estimate":
        force = lowpass(config.filter, config.Ts, "force_bar", load_force(u, f, m, acceleration))
        model.steps.append(force)
        estimate = force.output
    else:
        # G (m z3), not m G (z3): the same by linearity, and the filter's input stays an
        # expression of its own (the q31 range analysis bounds a filter by its input signal)
        inertial = lowpass(config.filter, config.Ts, "inertia_bar", m * acceleration)
        model.steps.append(inertial)
        if hc.pressure_filter_order:
            design = butterworth(hc.pressure_filter_order, pressure_cutoff(config), config.Ts,
                                 config.filter.discretisation)
            pressure = lowpass(FilterConfig(design.numerator, design.denominator,
                                            design.method), config.Ts, "u_bar",
                               _hydraulic_force(model, config, A, n, p_r, p_l))  # see above
            model.steps.append(pressure)
            u = pressure.output
        estimate = u - f - inertial.output
    return _finish(
        config, hc.name, model, clamped,
        outputs={"force": estimate, "velocity": velocity, "acceleration": acceleration,
                 "friction": f},
        description=f"HOSM load-force estimator, Levant differentiator with N = {hc.order} "
                    f"states, {hc.discretisation} (Ruderman, Fridman, Pasolli 2019, eqs. 24-29)"
                    + _variants(config),
        estimator="hosm",
        output_section="hosm_force" if hc.filter == "estimate" else "hosm_inertia_force",
    )


def _variants(config: Config) -> str:
    """What the description says of the variants a configuration switches on."""
    said = []
    if config.hosm.filter == "inertia":
        said.append("G on the inertial term m z3 only")
    if config.hosm.pressure_filter_order:
        said.append(f"u through a Butterworth low-pass of order "
                    f"{config.hosm.pressure_filter_order} at {config.hosm.pressure_cutoff:g} rad/s")
    return "; " + ", ".join(said) if said else ""


def _at_equilibrium(model: Block) -> None:
    """Each filter starts at the equilibrium of its input at the first sample: its input
    with every state at its initial value (the machine at rest: velocity and acceleration
    estimates 0, the friction relaxed), so that the first estimate is the static load u - f
    rather than 0 (docs/semantics.md, "Start at equilibrium")."""
    steps: list[tuple] = []
    for index, step in enumerate(model.steps):
        if isinstance(step, LinearFilter):
            # its gain matters only where a later step reads its output
            read = any(step.output in sp.sympify(_read_by(later)).free_symbols
                       for later in model.steps[index + 1:])
            steps.append(("filter", step.input, step.output, step.dc_gain if read else None))
        else:
            steps.append(("define", step.symbol, step.expr))
    initials = iter(_equilibrium_inputs(tuple((s.symbol, s.initial) for s in model.states),
                                        tuple(steps)))
    for index, step in enumerate(model.steps):
        if isinstance(step, LinearFilter):
            model.steps[index] = replace(step, initial=next(initials))


@functools.lru_cache(maxsize=64)
def _equilibrium_inputs(states: tuple[tuple[sp.Symbol, sp.Expr], ...],
                        steps: tuple[tuple, ...]) -> tuple[sp.Expr, ...]:
    """The filters' inputs at equilibrium, in order. sympy folds the substituted piecewise
    conditions slowly (a second or more with standstill = "hold"), and the expressions
    hold the parameters as symbols: configurations that differ only in their values
    (tune's candidates, a batch of variants) share one result, and so do low-passes of
    other coefficients whose output no later step reads (their gain is left out, None)."""
    values: dict[sp.Basic, sp.Expr] = dict(states)
    found = []
    for kind, *rest in steps:
        if kind == "filter":
            signal_in, output, dc_gain = rest
            initial = sp.sympify(signal_in).xreplace(values)
            found.append(initial)
            if dc_gain is not None:
                values[output] = initial * sp.Float(dc_gain) if initial != 0 else initial
        else:
            symbol, expr = rest
            values[symbol] = sp.sympify(expr).xreplace(values)
    return tuple(found)


def _read_by(step: LinearFilter | Definition) -> sp.Basic:
    return step.input if isinstance(step, LinearFilter) else step.expr


def _monitor(config: Config, model: Block, estimator: str) -> StatusFlag:
    """NOT_CONVERGED from the differentiator's output error e (`codegen.model.convergence`)."""
    window = filter_memory([s for s in model.steps if isinstance(s, LinearFilter)])
    # the presliding coordinate before this step (the state), while no reversal restarts it:
    # a sample later than p_new, and the friction's own arithmetic stays as it was
    presliding = signal("fr_p")
    defined = any(s.symbol == presliding for s in model.states)
    slid = sp.And(sp.Abs(presliding) >= 1, sp.Eq(signal("fr_d"), signal("fr_d_new")))
    return convergence_flag(model, signal("e"), error_bound(config, estimator), window,
                            slid if defined else None,
                            "counts" if config.sensors.counts else "m")


def _finish(config: Config, name: str, model: Block, clamped: StatusFlag,
            outputs: dict[str, sp.Expr], description: str, estimator: str,
            output_section: str) -> StepModel:
    converged = _monitor(config, model, estimator)
    _at_equilibrium(model)
    return StepModel(
        name=name,
        inputs=tuple(signal(n) for n in INPUT_NAMES),
        states=model.states,
        steps=model.steps,
        updates=model.updates,
        outputs=outputs,
        flags=[clamped, converged],
        parameters=model.parameters,
        description=description,
        input_ranges={n: getattr(config.ranges, n) for n in INPUT_NAMES},
        output_section=output_section,
    )


#: The estimators by the key that the configuration, the commands and the file names use:
#: the one registry (the order is the order of generated files and reports).
BUILDERS: dict[str, Callable[..., StepModel]] = {"sta": sta_estimator, "hosm": hosm_estimator}
#: Their keys.
ESTIMATORS = tuple(BUILDERS)


def build_models(config: Config, which: str = "all",
                 friction: FrictionLaw | None = None) -> list[StepModel]:
    """The estimators selected by `which` ("sta", "hosm" or "all"), in that order; with
    sensors.input = "counts" on the sensors' words (`codegen.model.counts`)."""
    if friction is not None and config.sensors.counts:
        raise UserError("a friction law of your own takes the velocity in m/s; with "
                        "sensors.input = \"counts\" the step's velocity is in counts/s: "
                        "use sensors.input = \"si\" with it")
    config = in_count_units(config)
    chosen = list(BUILDERS) if which == "all" else [which]
    return [BUILDERS[key](config, friction) for key in chosen]
