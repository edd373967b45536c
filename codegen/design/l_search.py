"""The search for L (eqs. 11 and 28): the L whose differentiator, run on a recorded stroke,
best reproduces a reference derivative: Sum (x' - x2_hat(L))^2 for the STA, Sum (x'' -
z3_hat(L))^2 for the HOSM.

The differentiator is the model's own block with L fed as an input, so the batched float64
reference runs a whole grid of L values at once. The reference derivative is the recording's
truth column (v or a) when it has one; otherwise, as the paper does, x differentiated by
central differences and low-pass filtered, forwards and backwards (no phase lag), by a
4th-order Butterworth at REFERENCE_CUTOFF_HZ after each differentiation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp
from scipy.optimize import minimize_scalar
from scipy.signal import butter, sosfiltfilt

from codegen.config import Config
from codegen.config.gains import STA_K1_PER_SQRT_K2, STA_K2_PER_L
from codegen.errors import UserError
from codegen.model.blocks import Block, StepModel, signal
from codegen.model.differentiators import levant, super_twisting
from codegen.records.scenario import Scenario
from codegen.reference import run_reference

#: Cut-off of the zero-phase low-pass applied after each numerical differentiation of x.
REFERENCE_CUTOFF_HZ = 20.0
#: Grid columns run in one batch (the progress bar advances per batch).
GRID_BATCH = 25
#: The bounded search stops when log10(L) is known to this tolerance, after about this many
#: single runs (for the progress bar's total; 10 or 11 on the trapezoid scenario, which is
#: `evaluations` less tune.L_grid in `tune --json`).
LOG10_TOLERANCE = 1e-3
EXPECTED_SEARCH_STEPS = 12


@dataclass(frozen=True)
class LSearch:
    """The cost curve over a log grid and the optimiser's L within it."""

    estimator: str
    reference: str  # where the reference derivative came from
    grid: np.ndarray
    cost: np.ndarray  # mean squared error at each grid L
    L: float
    best_cost: float
    evaluations: int


def reference_derivative(recording: Scenario, derivative: int) -> tuple[np.ndarray, str]:
    """x' (derivative 1) or x'' (2): the truth when recorded, else filtered differences."""
    column = {1: "v", 2: "a"}[derivative]
    if recording.truth is not None:
        return recording.truth[column], f"truth column {column}"
    if len(recording.t) < 64:
        raise UserError(f"{recording.name}: {len(recording.t)} samples; differentiating x (for "
                        "the L search, and for simulate's velocity error without a v column) "
                        "needs at least 64")
    sos = butter(4, REFERENCE_CUTOFF_HZ, fs=recording.fs, output="sos")
    values = recording.x
    for _ in range(derivative):
        values = sosfiltfilt(sos, np.gradient(values, 1.0 / recording.fs))
    return values, (f"x differentiated {derivative}x by central differences, each followed by "
                    f"a zero-phase 4th-order Butterworth low-pass at {REFERENCE_CUTOFF_HZ:g} Hz")


def differentiator_model(estimator: str, config: Config) -> StepModel:
    """The estimator's differentiator alone, with L an input: STA gains by eq. (10), HOSM
    gains as configured."""
    x, L = signal("x"), signal("L")
    if estimator == "sta":
        k2 = STA_K2_PER_L * L
        block = super_twisting(x, x, STA_K1_PER_SQRT_K2 * sp.sqrt(k2), k2, config.Ts)
    else:
        hosm = config.hosm
        block = levant(x, x, hosm.order, L, hosm.gains, config.Ts, hosm.discretisation)
    model = Block()
    model.include(block)
    velocity = model.define("v_hat", block.outputs["velocity"])
    acceleration = (model.define("a_hat", block.outputs["acceleration"])
                    if estimator == "hosm" else sp.Integer(0))
    zero = sp.Integer(0)
    return StepModel(name=f"{estimator}_differentiator", inputs=(x, L), states=model.states,
                     steps=model.steps, updates=model.updates,
                     outputs={"force": zero, "velocity": velocity,
                              "acceleration": acceleration, "friction": zero},
                     flags=[], parameters=model.parameters,
                     description=f"the {estimator} differentiator with L as an input")


def costs(model: StepModel, estimator: str, x: np.ndarray, reference: np.ndarray,
          values: np.ndarray) -> np.ndarray:
    """Mean squared derivative error for each L in `values`, all in one batch."""
    field = "velocity" if estimator == "sta" else "acceleration"
    result = run_reference(model, {"x": x[:, None], "L": np.asarray(values)[None, :]})
    return np.mean((result.outputs[field] - reference[:, None]) ** 2, axis=0)


def search_L(recording: Scenario, estimator: str, config: Config,
             progress: Callable[[int], None] | None = None) -> LSearch:
    """The cost over tune.L_grid values of L, log-spaced over [L / L_span, L * L_span] around
    the configured L, then scipy's bounded scalar search on log10(L) between the grid
    neighbours of the grid's minimum. `progress(n)` is told of every n evaluations done."""
    centre = config.sta.L if estimator == "sta" else config.hosm.L
    span = np.log10(config.tune.L_span)
    grid = np.logspace(np.log10(centre) - span, np.log10(centre) + span, config.tune.L_grid)
    reference, source = reference_derivative(recording, 1 if estimator == "sta" else 2)
    model = differentiator_model(estimator, config)
    curve = np.empty(len(grid))
    for start in range(0, len(grid), GRID_BATCH):
        part = grid[start:start + GRID_BATCH]
        curve[start:start + len(part)] = costs(model, estimator, recording.x, reference, part)
        if progress:
            progress(len(part))
    if not np.all(np.isfinite(curve)):
        raise UserError(f"{recording.name}: the differentiator diverges for some L in "
                        f"[{grid[0]:.3g}, {grid[-1]:.3g}]; narrow tune.L_span")
    best = int(np.argmin(curve))
    low, high = np.log10(grid[max(best - 1, 0)]), np.log10(grid[min(best + 1, len(grid) - 1)])
    evaluations = [0]

    def cost_at(log_L: float) -> float:
        evaluations[0] += 1
        if progress:
            progress(1)
        return float(costs(model, estimator, recording.x, reference, np.array([10**log_L]))[0])

    found = minimize_scalar(cost_at, bounds=(low, high), method="bounded",
                            options={"xatol": LOG10_TOLERANCE})
    L, value = 10 ** float(found.x), float(found.fun)
    if curve[best] < value:  # the grid point itself is better than the search's end
        L, value = float(grid[best]), float(curve[best])
    return LSearch(estimator, source, grid, curve, L, value, len(grid) + evaluations[0])
