"""The Python twins of the C kernels in templates/smo_fixed.h.jinja, vectorised on numpy int64.

Each function does exactly the integer operations of its C twin, so the two agree bit for bit
(tests/test_fixed_kernels.py proves it on edge values and on hypothesis-generated inputs).
numpy's >> on int64 is a floor shift, which the C side builds without shifting a negative
value. Scaling, rounding and overflow of each kernel are documented once, in the C header.
"""

from __future__ import annotations

import numpy as np

from codegen.fixed.coefficients import EXP2_Q30, LN2_Q31, LOG2_Q30, LOG2E_Q30, LOG_FRAC, SQRT2_Q32
from codegen.fixed.formats import Rounding

INT32_MIN = -(1 << 31)
INT32_MAX = (1 << 31) - 1
Array = np.ndarray


def _i64(x: object) -> Array:
    return np.asarray(x, dtype=np.int64)


def floor_shr(x: object, s: object) -> Array:
    return _i64(x) >> _i64(s)


def shr_round(x: object, s: object, rounding: Rounding) -> Array:
    x = _i64(x)
    if isinstance(s, int):  # the usual case: a shift fixed by the generator
        if rounding is Rounding.NEAREST and s > 0:
            x = x + (1 << (s - 1))
        return x >> s
    s = _i64(s)
    if rounding is Rounding.NEAREST:
        x = x + np.where(s > 0, np.left_shift(np.int64(1), np.maximum(s - 1, 0)), 0)
    return x >> s


def sat32(x: object) -> Array:
    return np.minimum(np.maximum(_i64(x), INT32_MIN), INT32_MAX)


def sadd(a: object, b: object) -> Array:
    return sat32(_i64(a) + _i64(b))


def ssub(a: object, b: object) -> Array:
    return sat32(_i64(a) - _i64(b))


def mul(a: object, b: object, s: int, rounding: Rounding) -> Array:
    return sat32(shr_round(_i64(a) * _i64(b), s, rounding))


def requant(a: object, shift: int, rounding: Rounding) -> Array:
    if shift > 0:
        return sat32(shr_round(a, shift, rounding))
    return sat32(_i64(a) * (np.int64(1) << np.int64(-shift)))


def store(a: object, shift: int, low: int, high: int, rounding: Rounding
          ) -> tuple[Array, Array]:
    """a moved to a state's format and held in [low, high]: (value, whether it was held)."""
    wide = shr_round(a, shift, rounding) if shift > 0 else _i64(a) * (np.int64(1) << -shift)
    return clamp(wide, low, high), (wide > high) | (wide < low)


def abs_sat(a: object) -> Array:
    a = _i64(a)
    return np.where(a == INT32_MIN, INT32_MAX, np.abs(a))


def sign(a: object) -> Array:
    return np.sign(_i64(a))


def minimum(a: object, b: object) -> Array:
    return np.minimum(_i64(a), _i64(b))


def maximum(a: object, b: object) -> Array:
    return np.maximum(_i64(a), _i64(b))


def clamp(a: object, low: int, high: int) -> Array:
    return np.minimum(np.maximum(_i64(a), low), high)


def isqrt64(n: object) -> Array:
    """floor(sqrt(n)) of unsigned 64-bit n, exactly, as the C's digit-by-digit loop gives it.

    A float64 estimate is within one of the root (it has 53 bits, the root at most 32);
    integer corrections make it exact. The twin needs the same result, not the same steps.
    """
    n = np.asarray(n, dtype=np.uint64)
    top = np.uint64(2**32 - 1)
    root = np.minimum(np.floor(np.sqrt(n.astype(np.float64))).astype(np.uint64), top)
    one = np.uint64(1)
    for _ in range(2):
        root = root - (root * root > n).astype(np.uint64)
    for _ in range(2):
        root = root + ((root < top) & ((root + one) * (root + one) <= n)).astype(np.uint64)
    return root


def sqrt(a: object, shift: int, rounding: Rounding) -> Array:
    """sqrt of a >= 0 (frac f) to frac g, shift = 2g - f in [0, 33]; negative a gives 0."""
    a = np.maximum(_i64(a), 0).astype(np.uint64)
    n = a << np.uint64(shift)
    root = isqrt64(n)
    if rounding is Rounding.NEAREST:
        root = np.where(n - root * root > root, root + np.uint64(1), root)
    return sat32(root.astype(np.int64))


def _horner(coefficients: tuple[int, ...], t31: Array) -> Array:
    p = np.full(t31.shape, coefficients[-1], dtype=np.int64)
    for c in coefficients[-2::-1]:
        p = ((p * t31 + (1 << 30)) >> 31) + c
    return p


def msb(a: object) -> Array:
    """Index of the highest set bit of a > 0 (0..62), by binary search as in C."""
    a = _i64(a)
    index = np.zeros(a.shape, dtype=np.int64)
    for step in (32, 16, 8, 4, 2, 1):
        high = (a >> index) >= (np.int64(1) << step)
        index = np.where(high, index + step, index)
    return index


def log2_split(a: object, f_in: int) -> tuple[Array, Array]:
    """log2 of a > 0 (frac f_in) as (integer exponent, mantissa log in s64.30)."""
    a = _i64(a)
    b = msb(a)
    m32 = a << (32 - b)  # mantissa in [1, 2) as s64.32
    big = m32 > SQRT2_Q32
    m32 = np.where(big, m32 >> 1, m32)
    exponent = b - f_in + big.astype(np.int64)
    return exponent, _horner(LOG2_Q30, (m32 - (1 << 32)) >> 1)


def log2(a: object, f_in: int) -> Array:
    """log2 of a > 0 (frac f_in in [0, 31]) in s32.26; a <= 0 gives INT32_MIN."""
    a = _i64(a)
    positive = a > 0
    exponent, mantissa_log = log2_split(np.where(positive, a, 1), f_in)
    result = exponent * (1 << LOG_FRAC) + shr_round(mantissa_log, 30 - LOG_FRAC,
                                                    Rounding.NEAREST)
    return np.where(positive, sat32(result), INT32_MIN)


def ln(a: object, f_in: int) -> Array:
    """Natural log of a > 0 (frac f_in) in s32.26, as log2(a) * ln 2."""
    l2 = log2(a, f_in)
    return np.where(l2 == INT32_MIN, INT32_MIN, mul(l2, LN2_Q31, 31, Rounding.NEAREST))


def exp2_core(y: object, f_y: int, f_out: int, rounding: Rounding) -> Array:
    """2^(y / 2^f_y) for int64 y, f_y in [0, 62], in frac f_out, saturated; tiny gives 0."""
    y = _i64(y)
    n = y >> f_y
    fraction = y - n * (np.int64(1) << f_y)
    t31 = fraction >> (f_y - 31) if f_y >= 31 else fraction << (31 - f_y)
    poly = _horner(EXP2_Q30, t31)
    shift = n + f_out - 30
    left = np.minimum(np.maximum(shift, 0), 32)
    grown = np.where(shift > 31, INT32_MAX, sat32(poly * (np.int64(1) << left)))
    right = np.minimum(np.maximum(-shift, 0), 63)
    shrunk = np.where(-shift > 62, 0, shr_round(poly, right, rounding))
    return np.where(shift >= 0, grown, sat32(shrunk))


def exp(x: object, f_x: int, f_out: int, rounding: Rounding) -> Array:
    """e^(x / 2^f_x), f_x in [0, 32], in frac f_out: exp2 of x * log2(e)."""
    return exp2_core(_i64(x) * LOG2E_Q30, f_x + 30, f_out, rounding)


def power(a: object, f_in: int, k: int, f_out: int, rounding: Rounding) -> Array:
    """a^(k / 2^30) for a > 0 (frac f_in), via exp2(k log2 a) in s64.56; 0 at a <= 0."""
    a = _i64(a)
    positive = a > 0
    exponent, mantissa_log = log2_split(np.where(positive, a, 1), f_in)
    y = exponent * np.int64(k) * (1 << 26) + shr_round(mantissa_log * np.int64(k), 4,
                                                        Rounding.NEAREST)
    return np.where(positive, exp2_core(y, 56, f_out, rounding), 0)


def power_constant(numerator: int, denominator: int) -> int:
    """k of smo_power for the exponent numerator/denominator, which must be in (-2, 2)."""
    k = round(numerator / denominator * (1 << 30))
    if not -(1 << 31) < k < (1 << 31):
        raise ValueError(f"exponent {numerator}/{denominator}: smo_power needs |exponent| < 2")
    return k
