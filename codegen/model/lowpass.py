"""The low-pass G(s) of eq. (23) and its discretisation (scipy does the transform maths)."""

from __future__ import annotations

import numpy as np
import sympy as sp
from scipy.signal import cont2discrete

from codegen.config import FilterConfig
from codegen.model.blocks import LinearFilter, signal

#: The Laplace variable of the continuous filter.
s = sp.Symbol("s")

_SCIPY_METHOD = {"tustin": "bilinear", "zoh": "zoh"}


def transfer_function(numerator: tuple[float, ...], denominator: tuple[float, ...]) -> sp.Expr:
    """G(s) as a sympy rational function, coefficients highest power first."""
    def poly(coeffs: tuple[float, ...]) -> sp.Expr:
        return sp.Add(*(sp.Float(c) * s ** (len(coeffs) - 1 - i) for i, c in enumerate(coeffs)))

    return poly(numerator) / poly(denominator)


def discretise(filt: FilterConfig, Ts: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(b, a) of G(z) with a[0] == 1 and len(b) == len(a): Tustin without prewarping, or ZOH."""
    system = (list(filt.numerator), list(filt.denominator))
    num_d, den_d, _ = cont2discrete(system, Ts, method=_SCIPY_METHOD[filt.discretisation])
    b = np.atleast_1d(np.squeeze(num_d)).astype(float)
    a = np.asarray(den_d, dtype=float)
    b = np.concatenate([np.zeros(len(a) - len(b)), b]) if len(b) < len(a) else b[-len(a):]
    return tuple(float(c) for c in b / a[0]), tuple(float(c) for c in a / a[0])


def lowpass(filt: FilterConfig, Ts: float, name: str, input_expr: sp.Expr) -> LinearFilter:
    """The discretised G applied to `input_expr`; its output is the signal `name`."""
    b, a = discretise(filt, Ts)
    return LinearFilter(
        name=name,
        input=input_expr,
        output=signal(name),
        b=b,
        a=a,
        continuous=transfer_function(filt.numerator, filt.denominator),
        method=filt.discretisation,
    )
