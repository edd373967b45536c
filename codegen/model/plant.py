"""The single-rod cylinder, eq. (1): m x'' + f(x') + F = u with u = A (p_r - n p_l)."""

from __future__ import annotations

import sympy as sp


def hydraulic_force(A: sp.Expr, n: sp.Expr, p_r: sp.Expr, p_l: sp.Expr) -> sp.Expr:
    """u = A (p_r - n p_l): the net force of the two chambers."""
    return A * (p_r - n * p_l)


def load_force(u: sp.Expr, friction: sp.Expr, m: sp.Expr, acceleration: sp.Expr) -> sp.Expr:
    """F = u - f - m x'': eq. (1) solved for the external load."""
    return u - friction - m * acceleration
