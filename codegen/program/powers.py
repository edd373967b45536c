"""Rational powers lowered to square roots, cube roots and multiplies, as one would by hand.

x^(3/4) becomes sqrt(x) * sqrt(sqrt(x)), x^(3/2) becomes x * sqrt(x), x^(2/3) becomes
cbrt(x)^2; a root up to the 8th that neither chain expresses (1/5, say) is one RootN and
multiplies; other exponents (1.7 = 17/10) stay a single pow().
The root nodes are opaque functions, so sympy cannot fold them back into a power and common
subexpression elimination shares each root between the terms that use it.
"""

from __future__ import annotations

from fractions import Fraction

import sympy as sp


class Sqrt(sp.Function):
    """The square root of a non-negative argument (C sqrt)."""

    nargs = 1


class Cbrt(sp.Function):
    """The real cube root (C cbrt)."""

    nargs = 1


class RootN(sp.Function):
    """x^(1/n) for an integer n that no sqrt/cbrt chain expresses."""

    nargs = 2


#: Largest root taken as a root node; the HOSM orders need up to 8. An exponent such as
#: 17/10 stays one pow() call, cheaper than a tenth root and seven multiplies.
MAX_ROOT = 8


def _as_fraction(exponent: sp.Expr) -> Fraction | None:
    """The exponent as an exact small fraction, or None (then pow() it stays)."""
    if exponent.is_Rational:
        return Fraction(int(exponent.p), int(exponent.q))
    if exponent.is_Float:
        frac = Fraction(float(exponent)).limit_denominator(64)
        if float(frac) == float(exponent):
            return frac
    return None


def _root(base: sp.Expr, q: int) -> sp.Expr:
    """base^(1/q) as a chain: sqrt for each factor 2, cbrt for one factor 3, else RootN."""
    twos = 0
    while q % 2 == 0:
        q //= 2
        twos += 1
    node = base
    for _ in range(twos):
        node = Sqrt(node)
    if q == 3:
        node = Cbrt(node)
    elif q != 1:
        node = RootN(node, q)
    return node


def _lower_power(base: sp.Expr, frac: Fraction) -> sp.Expr:
    if frac < 0:
        return 1 / _lower_power(base, -frac)
    whole, rest = divmod(frac.numerator, frac.denominator)
    result = base**whole
    if not rest:
        return result
    q = frac.denominator
    if q & (q - 1) == 0:  # dyadic: one factor per binary digit, sqrt(x)*sqrt(sqrt(x))...
        node, bit = base, q // 2
        while bit:
            node = Sqrt(node)
            if rest & bit:
                result *= node
            bit //= 2
        return result
    return result * _root(base, q) ** rest


def lower_powers(expr: sp.Basic) -> sp.Basic:
    """Rewrite every Pow with a known rational exponent into roots and multiplies."""
    if not expr.args:
        return expr
    args = [lower_powers(a) for a in expr.args]
    if isinstance(expr, sp.Pow):
        base, exponent = args
        frac = _as_fraction(exponent)
        if frac is not None and 1 < frac.denominator <= MAX_ROOT:
            return _lower_power(base, frac)
        if frac is not None and frac.denominator > MAX_ROOT:
            return sp.Pow(base, exponent)
        if frac is not None:
            return base ** sp.Integer(frac.numerator)
        return sp.Pow(base, exponent)
    return expr.func(*args)
