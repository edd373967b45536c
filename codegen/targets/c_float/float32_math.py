"""expf and logf for the float32 target, in float arithmetic alone, so that every IEEE-754
target computes the same bits (newlib's and glibc's expf and logf round differently on some
arguments). Printed into each float32 file as static helpers; no libm, no division.

The constants are committed data (a fit by numpy could differ in its last bit between
machines); `tests/test_float32_math.py` measures the error against float64 numpy: at most
1.5 ULP for expf and 2.5 ULP for logf, over the whole float range they cover.
"""

from __future__ import annotations

import math

#: 1/k!, k = 0..7: e^r on |r| <= ln(2)/2 (Taylor; the next term is below 1e-8 relative).
EXP_TAYLOR = tuple(1.0 / math.factorial(k) for k in range(8))
#: log(1 + t) / t on [sqrt(1/2) - 1, sqrt(2) - 1), degree 9: a least-squares fit at 400
#: Chebyshev nodes, each coefficient rounded to float.
LOG1P_OVER_T = (1.0, -0.49999988, 0.33333325, -0.25001585, 0.20002072, -0.16609126,
                0.14180079, -0.13240843, 0.1291417, -0.07638592)
#: ln 2 split for Cody-Waite range reduction: a head with 16 bits, exact in float, and the rest.
LN2_HEAD = 0.693145751953125
LN2_TAIL = 1.42860677e-06
LOG2_E = 1.44269504


def _horner(literal, coefficients: tuple[float, ...], variable: str) -> str:
    text = literal(coefficients[-1])
    for c in reversed(coefficients[:-1]):
        text = f"{literal(c)} + {variable} * ({text})"
    return text


def definitions(prefix: str, literal) -> dict[str, str]:
    """{helper name: C definition} for `{prefix}expf` and `{prefix}logf`."""
    exp_poly = _horner(literal, EXP_TAYLOR, "r")
    log_poly = _horner(literal, LOG1P_OVER_T, "t")
    return {
        "expf": f"""/* e^x in float alone, the same bits on every target: x = k ln2 + r
 * (Cody-Waite), e^r by its Taylor polynomial to r^7, times 2^k set in the exponent bits.
 * 0 below -87.33 (no subnormal results); x is held at 88 above (e^88 < FLT_MAX). */
static float {prefix}expf(float x)
{{
    float result = {literal(0.0)};
    if (x >= {literal(-87.33)}) {{
        const float held = (x > {literal(88.0)}) ? {literal(88.0)} : x;
        const float half = (held < {literal(0.0)}) ? {literal(-0.5)} : {literal(0.5)};
        const float k = (float)(int32_t)(held * {literal(LOG2_E)} + half);
        const float r = (held - k * {literal(LN2_HEAD)}) - k * {literal(LN2_TAIL)};
        const int32_t biased = (int32_t)k + 127;
        union {{ uint32_t bits; float value; }} scale; /* 2^k: C99 reads a union as either */
        scale.bits = (uint32_t)biased << 23;
        result = ({exp_poly}) * scale.value;
    }}
    return result;
}}""",
        "logf": f"""/* ln x for x > 0 in float alone, the same bits on every target: x = m 2^e
 * with m in [sqrt(1/2), sqrt(2)), ln m = t q(t) with t = m - 1 and q of degree 9, plus
 * e ln2 in two parts; subnormal x is scaled first. x <= 0 gives -FLT_MAX. */
static float {prefix}logf(float x)
{{
    float result = {literal(-3.40282347e38)};
    if (x > {literal(0.0)}) {{
        const bool subnormal = x < {literal(1.17549435e-38)};
        union {{ uint32_t bits; float value; }} word;
        uint32_t field;
        int32_t exponent;
        float m;
        word.value = subnormal ? x * {literal(8388608.0)} : x;
        field = (word.bits >> 23) & 0xFFu;
        exponent = (int32_t)field - (subnormal ? 150 : 127);
        word.bits = (word.bits & 0x007FFFFFu) | 0x3F800000u;
        m = word.value;
        if (m > {literal(1.41421356)}) {{
            m = m * {literal(0.5)};
            exponent = exponent + 1;
        }}
        {{
            const float t = m - {literal(1.0)};
            result = (float)exponent * {literal(LN2_HEAD)}
                     + (t * ({log_poly}) + (float)exponent * {literal(LN2_TAIL)});
        }}
    }}
    return result;
}}""",
    }
