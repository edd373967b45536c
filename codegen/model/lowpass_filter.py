"""The low-pass G(s) of eq. (23) and its discretisation (scipy does the transform maths)."""

from __future__ import annotations

import functools
import math
import warnings

import numpy as np
import sympy as sp
from scipy.linalg import LinAlgWarning
from scipy.signal import BadCoefficients, cont2discrete

from codegen.config import FilterConfig
from codegen.errors import UserError
from codegen.model.blocks import LinearFilter, signal

#: The Laplace variable of the continuous filter.
s = sp.Symbol("s")

_SCIPY_METHOD = {"tustin": "bilinear", "zoh": "zoh"}

#: How far from 1 the DC gain of the discretised coefficients, rounded to the target's type,
#: may be. float32 loses about its epsilon over 1 + a1 + a2, which shrinks as fs grows (eq. 23:
#: 2.7e-6 at 2 kHz, 2.3e-4 at 5 kHz, 3.5e-4 at 10 kHz, 2.3e-3 at 20 kHz, 8 % at 100 kHz);
#: 1e-3 keeps a steady load's error a tenth of the 1 % the float targets are held to.
DC_GAIN_TOLERANCE = {"float64": 1e-6, "float32": 1e-3}
_NUMPY_TYPE = {"float64": np.float64, "float32": np.float32}


def transfer_function(numerator: tuple[float, ...], denominator: tuple[float, ...]) -> sp.Expr:
    """G(s) as a sympy rational function, coefficients highest power first."""
    def poly(coeffs: tuple[float, ...]) -> sp.Expr:
        return sp.Add(*(sp.Float(c) * s ** (len(coeffs) - 1 - i) for i, c in enumerate(coeffs)))

    return poly(numerator) / poly(denominator)


@functools.lru_cache(maxsize=256)
def discretise(filt: FilterConfig, Ts: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(b, a) of G(z) with a[0] == 1 and len(b) == len(a): Tustin without prewarping, or ZOH.
    Cached: a design search builds many models of the same filter."""
    system = (list(filt.numerator), list(filt.denominator))
    with warnings.catch_warnings():
        # scipy warns of tiny leading coefficients and ill-conditioned solves; what matters
        # is whether the result keeps the filter's DC gain, which check_dc_gain judges
        warnings.simplefilter("ignore", BadCoefficients)
        warnings.simplefilter("ignore", LinAlgWarning)
        num_d, den_d, _ = cont2discrete(system, Ts, method=_SCIPY_METHOD[filt.discretisation])
    b = np.atleast_1d(np.squeeze(num_d)).astype(float)
    a = np.asarray(den_d, dtype=float)
    b = np.concatenate([np.zeros(len(a) - len(b)), b]) if len(b) < len(a) else b[-len(a):]
    return tuple(float(c) for c in b / a[0]), tuple(float(c) for c in a / a[0])


def check_dc_gain(filt: FilterConfig, Ts: float, target: str) -> None:
    """Refuse a filter whose discretised coefficients, in the target's type, do not pass a
    steady load unchanged (G(s) has DC gain 1; G(z) at z = 1 is sum(b) / sum(a))."""
    b, a = discretise(filt, Ts)
    kind = _NUMPY_TYPE[target]
    total_b = math.fsum(float(kind(c)) for c in b)
    total_a = math.fsum(float(kind(c)) for c in a)
    gain = total_b / total_a if total_a != 0.0 else math.inf
    if not abs(gain - 1.0) <= DC_GAIN_TOLERANCE[target]:
        raise UserError(
            f"the filter {list(filt.numerator)} / {list(filt.denominator)} discretised "
            f"({filt.discretisation}, Ts = {Ts:g} s) in {target} has DC gain {gain:.9g}, not 1 "
            f"within {DC_GAIN_TOLERANCE[target]:g}: its poles are too close to z = 1 for this "
            "sampling rate; allowed: a cut-off nearer the sampling rate, or a lower sampling.fs")


def lowpass(filt: FilterConfig, Ts: float, name: str, input_expr: sp.Expr) -> LinearFilter:
    """The discretised G applied to `input_expr`; its output is the signal `name`. A filter
    whose float64 coefficients already miss its DC gain is refused here, for every target
    (before its l1 gain or the q31 ranges are computed from poles at z = 1)."""
    check_dc_gain(filt, Ts, "float64")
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
