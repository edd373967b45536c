"""The true friction of a simulated run: the friction model stepped on a fine time grid,
driven by the true velocity (not by any estimate)."""

from __future__ import annotations

import numpy as np
import sympy as sp

from codegen.model.blocks import Definition
from codegen.model.friction import FrictionLaw


def true_friction(law: FrictionLaw, velocity: np.ndarray, dt: float) -> np.ndarray:
    """Friction force at each point of the fine grid, the law's state starting at zero."""
    v = sp.Symbol("v_true", real=True)
    blk = law.block(v, dt)
    defs = [(s.symbol, s.expr) for s in blk.steps if isinstance(s, Definition)]
    states = [s.symbol for s in blk.states]
    args = [*blk.parameters, v, *states]
    results = [blk.updates[s] for s in states] + [blk.outputs["friction"]]
    step = sp.lambdify(args, results, modules="math", cse=lambda exprs: (defs, exprs))
    params = list(blk.parameters.values())
    state = [float(s.initial) for s in blk.states]
    force = np.empty(len(velocity))
    for k, vk in enumerate(velocity.tolist()):
        *state, force[k] = step(*params, vk, *state)
    return force
