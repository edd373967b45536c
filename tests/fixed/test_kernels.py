"""The fixed-point kernels: C and Python twins equal bit for bit on edge values and on
hypothesis-generated inputs, and each within its documented error against exact or
high-precision references (densely measured)."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from codegen.fixed import Rounding
from codegen.fixed import kernels as py
from codegen.fixed.coefficients import ERROR_BOUNDS, LOG_FRAC
from codegen.targets.q31.kernel_header import HEADER_NAME, kernel_headers
from firmware_sim.runners.harness import compile_cached

I32 = st.integers(-(2**31), 2**31 - 1)
EDGES = np.array([-(2**31), -(2**31) + 1, -(2**30), -3, -2, -1, 0, 1, 2, 3, 2**30,
                  2**31 - 2, 2**31 - 1], dtype=np.int64)
ROUNDINGS = [Rounding.NEAREST, Rounding.FLOOR]

# name: C expression over x[i], a[i], b[i] and the parameters p, q, k, r
WRAPPERS = {
    "floor_shr": "smo_floor_shr(x[i], (uint32_t)p)",
    "shr_round": "smo_shr_round(x[i], (uint32_t)p, (smo_rounding_t)r)",
    "sat32": "smo_sat32(x[i])",
    "add": "a[i] + b[i]",  # the generated code's + and - on words: plain int32
    "neg": "-a[i]",
    "mul": "smo_mul(a[i], b[i], (uint32_t)p, (smo_rounding_t)r)",
    "requant": "smo_requant(a[i], (int32_t)p, (smo_rounding_t)r)",
    "abs_sat": "smo_abs(a[i])",
    "sign": "smo_sign(a[i])",
    "clamp": "smo_clamp(a[i], (int32_t)p, (int32_t)q)",
    "minimum": "smo_min(a[i], b[i])",
    "maximum": "smo_max(a[i], b[i])",
    "sqrt": "smo_sqrt(a[i], (uint32_t)p, (smo_rounding_t)r)",
    "log2": "smo_log2(a[i], (uint32_t)p)",
    "ln": "smo_ln(a[i], (uint32_t)p)",
    "exp2_core": "smo_exp2(x[i], (uint32_t)p, (uint32_t)q, (smo_rounding_t)r)",
    "exp2_scale": "smo_exp2_scale((uint32_t)x[i], (uint32_t)p, (smo_rounding_t)r)",
    "exp": "smo_exp(a[i], (uint32_t)p, (uint32_t)q, (smo_rounding_t)r)",
    "power": "smo_power(a[i], (uint32_t)p, (int32_t)k, (uint32_t)q, (smo_rounding_t)r)",
    "msb": "(int64_t)smo_msb(a[i])",
    "mulhi_round": "smo_mulhi_round(a[i], b[i])",
    "mulhi_floor": "smo_mulhi_floor(a[i], b[i])",
}


def compile_kernels(tmp_path_factory, prefix: str, defines: str = ""):
    """Every kernel behind a vectorised wrapper, with `defines` before the header."""
    directory = tmp_path_factory.mktemp(prefix)
    for header, text in kernel_headers().items():
        (directory / header).write_text(text)
    cdefs, bodies = [], []
    for name, expr in WRAPPERS.items():
        signature = (f"void v_{name}(const int64_t *x, const int32_t *a, const int32_t *b, "
                     "int64_t *out, size_t n, int64_t p, int64_t q, int64_t k, int r)")
        cdefs.append(signature + ";")
        bodies.append(signature + " { size_t i; for (i = 0; i < n; ++i) out[i] = (int64_t)"
                      f"({expr}); }}")
    cdefs.append("void isqrt_top(const uint32_t *u, uint32_t *out, size_t n);")
    bodies.append("void isqrt_top(const uint32_t *u, uint32_t *out, size_t n) "
                  "{ size_t i; for (i = 0; i < n; ++i) out[i] = smo_isqrt_top(u[i]); }")
    store = ("int32_t store(int32_t a, int32_t shift, int32_t lo, int32_t hi, int r, "
             "uint32_t *status)")
    cdefs.append(store + ";")
    bodies.append(store + " { return smo_store(a, shift, lo, hi, (smo_rounding_t)r, status, "
                  "4u); }")
    source = defines + f'#include "{HEADER_NAME}"\n' + "\n".join(bodies)
    return compile_cached(prefix, "\n".join(cdefs), source, [], [directory])


@pytest.fixture(scope="module")
def c(tmp_path_factory):
    return compile_kernels(tmp_path_factory, "kernels")


@pytest.fixture(scope="module")
def c_hardware_divide(tmp_path_factory):
    """The kernels as a core with a hardware divide has them (the square root's other form)."""
    return compile_kernels(tmp_path_factory, "kernels_divide", "#define SMO_HARDWARE_DIVIDE 1\n")


#: The square root's two forms, products alone and the hardware divide: the same bits.
SQRT_FORMS = ["c", "c_hardware_divide"]


@pytest.fixture(scope="module")
def c_armv6m(tmp_path_factory):
    """The ARMv6-M (Cortex-M0) branches of the products, compiled on the host."""
    directory = tmp_path_factory.mktemp("kernels_armv6m")
    for header, text in kernel_headers().items():
        (directory / header).write_text(text)
    cdef = ("int32_t mulhi_round(int32_t a, int32_t b); int32_t mulhi_floor(int32_t a, "
            "int32_t b); int64_t smul32(int32_t a, int32_t b);")
    source = (f'#define __ARM_ARCH_6M__ 1\n#include "{HEADER_NAME}"\n'
              "int32_t mulhi_round(int32_t a, int32_t b) { return smo_mulhi_round(a, b); }\n"
              "int32_t mulhi_floor(int32_t a, int32_t b) { return smo_mulhi_floor(a, b); }\n"
              "int64_t smul32(int32_t a, int32_t b) { return smo_smul32(a, b); }\n")
    return compile_cached("kernels_armv6m", cdef, source, [], [directory])


def run_c(c, name, a=None, b=None, x=None, p=0, q=0, k=0, rounding=Rounding.NEAREST):
    n = len(next(v for v in (a, b, x) if v is not None))
    arrays = {}
    for key, value, dtype in (("x", x, np.int64), ("a", a, np.int32), ("b", b, np.int32)):
        arrays[key] = np.ascontiguousarray(value if value is not None else np.zeros(n),
                                           dtype=dtype)
    out = np.zeros(n, dtype=np.int64)
    ffi = c.ffi

    def pointer(array: np.ndarray, ctype: str) -> object:
        return ffi.cast(f"{ctype} *", array.ctypes.data)

    getattr(c.lib, f"v_{name}")(
        pointer(arrays["x"], "int64_t"), pointer(arrays["a"], "int32_t"),
        pointer(arrays["b"], "int32_t"), pointer(out, "int64_t"),
        n, p, q, k, 0 if rounding is Rounding.NEAREST else 1)
    return out


def pairs(values):
    a, b = np.meshgrid(values, values)
    return a.ravel(), b.ravel()


def fitting(exact: list[int]) -> np.ndarray:
    """Where an exact result fits int32: the domain of the kernels that do not saturate,
    which is all the generated code gives them (tests/fixed/test_saturation.py)."""
    return np.array([-(2**31) <= v < 2**31 for v in exact], dtype=bool)


def _shr(value: int, s: int, rounding: Rounding) -> int:
    """value / 2^s rounded as `rounding`, on Python integers (s <= 0: times 2^-s)."""
    if s <= 0:
        return value << -s
    return (value + ((1 << (s - 1)) if rounding is Rounding.NEAREST else 0)) >> s


def check_in_range_arithmetic(c, a, b, s, shift, rounding) -> None:
    """add, neg, mul and requant, C against twin and against exact integers, wherever the
    exact result fits int32 (outside, C would overflow: the generator never goes there)."""
    la, lb = a.tolist(), b.tolist()
    cases = {
        "add": ([x + y for x, y in zip(la, lb, strict=True)], {"a": a, "b": b},
                lambda m: py.add(a[m], b[m])),
        "neg": ([-x for x in la], {"a": a}, lambda m: py.neg(a[m])),
        "mul": ([_shr(x * y, s, rounding) for x, y in zip(la, lb, strict=True)],
                {"a": a, "b": b, "p": s}, lambda m: py.mul(a[m], b[m], s, rounding)),
        "requant": ([_shr(x, shift, rounding) for x in la], {"a": a, "p": shift},
                    lambda m: py.requant(a[m], shift, rounding)),
    }
    for name, (exact, arguments, twin) in cases.items():
        inside = fitting(exact)
        if not inside.any():
            continue
        picked = {k: (v[inside] if isinstance(v, np.ndarray) else v)
                  for k, v in arguments.items()}
        out = run_c(c, name, rounding=rounding, **picked)
        np.testing.assert_array_equal(out, twin(inside), err_msg=name)
        assert out.tolist() == [v for v, ok in zip(exact, inside, strict=True) if ok], name


# --- bit for bit, edge values ------------------------------------------------------------
@pytest.mark.parametrize("rounding", ROUNDINGS)
def test_arithmetic_edges(c, rounding):
    a, b = pairs(EDGES)
    for s, shift in zip((0, 1, 15, 30, 31, 32, 45, 62, 62), (-32, -5, -1, 0, 1, 2, 31, 40, 62),
                        strict=True):
        check_in_range_arithmetic(c, a, b, s, shift, rounding)


@pytest.mark.parametrize("rounding", ROUNDINGS)
def test_rounding_ties(c, rounding):
    """Exact halves round up (NEAREST) or down (FLOOR), for both signs."""
    for s in (1, 3, 17, 40):
        half = 1 << (s - 1)
        x = np.array([half, -half, 3 * half, -3 * half, half - 1, -half + 1], dtype=np.int64)
        out = run_c(c, "shr_round", x=x, p=s, rounding=rounding)
        np.testing.assert_array_equal(out, py.shr_round(x, s, rounding))
        exact = [math.floor(v / 2**s + (0.5 if rounding is Rounding.NEAREST else 0.0))
                 for v in x.tolist()]
        assert out.tolist() == exact


def test_mulhi_round_is_the_rounded_high_word(c):
    """SMMULR's result: floor((a b + 2^31) / 2^32), exactly, on the edges and the ties."""
    a, b = pairs(EDGES)
    ties = np.array([1 << 16, -(1 << 16), 3 << 16, -(3 << 16), (1 << 16) + 1], dtype=np.int64)
    a = np.concatenate([a, ties, ties])
    b = np.concatenate([b, ties, -ties])
    out = run_c(c, "mulhi_round", a=a, b=b)
    np.testing.assert_array_equal(out, py.mulhi_round(a, b))
    exact = [(x * y + 2**31) // 2**32 for x, y in zip(a.tolist(), b.tolist(), strict=True)]
    assert out.tolist() == exact
    floored = run_c(c, "mulhi_floor", a=a, b=b)
    assert floored.tolist() == [x * y // 2**32 for x, y in zip(a.tolist(), b.tolist(),
                                                              strict=True)]
    # the estimator's products at shift 32 are these high words, in either rounding
    for rounding, words in ((Rounding.NEAREST, out), (Rounding.FLOOR, floored)):
        np.testing.assert_array_equal(run_c(c, "mul", a=a, b=b, p=32, rounding=rounding),
                                      words)


@pytest.mark.parametrize("rounding", ROUNDINGS)
def test_products_beyond_the_high_word_are_exact(c, rounding):
    """Shifts 33 to 62 take the floored high word and a 32-bit shift: exactly the rounded
    a b / 2^s, on random factors and on products whose dropped bits are an exact half."""
    rng = np.random.default_rng(7)
    for s in range(33, 63):
        a = rng.integers(-(2**31), 2**31, 400)
        b = rng.integers(-(2**31), 2**31, 400)
        # a (-2^31) = -/+ 1/2 and 3/2 of 2^s: the ties
        ties = [m * (1 << (s - 32)) for m in (1, -1, 3, -3) if abs(m) << (s - 32) < 2**31]
        a = np.concatenate([a, ties, EDGES])
        b = np.concatenate([b, np.full(len(ties), -(2**31)), EDGES[::-1]])
        exact = [_shr(x * y, s, rounding) for x, y in zip(a.tolist(), b.tolist(), strict=True)]
        out = run_c(c, "mul", a=a, b=b, p=s, rounding=rounding)
        assert out.tolist() == exact, s
        np.testing.assert_array_equal(out, py.mul(a, b, s, rounding))


def test_armv6m_high_words_at_the_extremes(c_armv6m):
    """The ARMv6-M high word's partial sums are proven inside int32 at the extremes of both
    factors' halves: check exactly there (and around), in both roundings."""
    halves = [0, 1, 0x7FFF, 0x8000, 0xFFFF]
    values = sorted({v for h in (-0x8000, -1, 0, 1, 0x7FFF) for low in halves
                     for v in (h * 65536 + low,) if -(2**31) <= v < 2**31} | set(EDGES.tolist()))
    for x in values:
        for y in values:
            assert c_armv6m.lib.mulhi_round(x, y) == (x * y + 2**31) >> 32, (x, y)
            assert c_armv6m.lib.mulhi_floor(x, y) == (x * y) >> 32, (x, y)


@settings(max_examples=300, deadline=None)
@given(a=I32, b=I32)
def test_armv6m_products_agree(c_armv6m, a, b):
    for x, y in ((a, b), (a, -(2**31)), (2**31 - 1, b), (a, 1 << 16), (-(1 << 16), b)):
        assert c_armv6m.lib.mulhi_round(x, y) == (x * y + 2**31) >> 32
        assert c_armv6m.lib.mulhi_floor(x, y) == (x * y) >> 32
        assert c_armv6m.lib.smul32(x, y) == x * y


def test_simple_kernels_edges(c):
    a, b = pairs(EDGES)
    np.testing.assert_array_equal(run_c(c, "abs_sat", a=EDGES), py.abs_sat(EDGES))
    assert py.abs_sat(-(2**31)) == 2**31 - 1
    np.testing.assert_array_equal(run_c(c, "sign", a=EDGES), py.sign(EDGES))
    np.testing.assert_array_equal(run_c(c, "clamp", a=EDGES, p=-5, q=7), py.clamp(EDGES, -5, 7))
    np.testing.assert_array_equal(run_c(c, "minimum", a=a, b=b), py.minimum(a, b))
    np.testing.assert_array_equal(run_c(c, "maximum", a=a, b=b), py.maximum(a, b))
    wide = np.array([-(2**62), -(2**31) - 1, -(2**31), 0, 2**31 - 1, 2**31, 2**62], np.int64)
    np.testing.assert_array_equal(run_c(c, "sat32", x=wide), py.sat32(wide))
    np.testing.assert_array_equal(run_c(c, "floor_shr", x=wide, p=3), py.floor_shr(wide, 3))


@pytest.mark.parametrize("rounding", ROUNDINGS)
@pytest.mark.parametrize(("low", "high"), [(-(2**31), 2**31 - 1), (-1000, 7), (-3, -3),
                                           (-1001, 1003), (-1614018117, 1361444355)])
def test_store_holds_the_range_and_says_so(c, rounding, low, high):
    for shift in (-32, -31, -30, -3, -1, 0, 1, 5, 31, 32, 62):
        value, hit = py.store(EDGES, shift, low, high, rounding)
        for a, v, h in zip(EDGES.tolist(), value.tolist(), hit.tolist(), strict=True):
            status = c.ffi.new("uint32_t *", 1)
            r = 0 if rounding is Rounding.NEAREST else 1
            assert c.lib.store(a, shift, low, high, r, status) == v
            assert status[0] == (1 | (4 if h else 0))  # other bits are kept
    # Independent of the twins: exact arithmetic on Python integers, at the words whose
    # stored value is next to a bound.
    r = 0 if rounding is Rounding.NEAREST else 1
    for shift in (-30, -7, -3, -1, 0, 1, 3, 31):
        scale = 2.0**-shift
        near = {int(bound / scale) + d for bound in (low, high) for d in range(-3, 4)}
        for a in sorted(v for v in near if -(2**31) <= v < 2**31):
            if shift <= 0:
                wide = a << -shift
            else:
                wide = (a + (2 ** (shift - 1) if rounding is Rounding.NEAREST else 0)) >> shift
            status = c.ffi.new("uint32_t *", 0)
            assert c.lib.store(a, shift, low, high, r, status) == min(max(wide, low), high)
            assert status[0] == (4 if not low <= wide <= high else 0), (a, shift)
    for a in (2**31 - 1, 5, -5, 1000, -2000):
        wide = a * 2
        held = min(max(wide, low), high)
        value, hit = py.store(a, -1, low, high, Rounding.NEAREST)
        assert int(value) == held and bool(hit) == (held != wide)


@pytest.mark.parametrize("form", SQRT_FORMS)
def test_isqrt_top_is_exact(form, request):
    """floor(sqrt(u 2^32)) over every 4099th u of [2^30, 2^32) and at both sides of the roots'
    steps: where the high digit steps (u = s^2 - 1, s^2) and where the whole root does (the
    first and last u of each root R), for roots spread over the range."""
    c = request.getfixturevalue(form)
    rng = np.random.default_rng(0)
    high = rng.integers(2**15, 2**16, 3000)
    roots = rng.integers(2**31, 2**32 - 1, 3000).astype(object)
    values = [*range(2**30, 2**32, 4099), 2**30, 2**30 + 1, 2**31, 2**32 - 2, 2**32 - 1]
    values += [int(s) * int(s) + d for s in high for d in (-1, 0)]
    values += [-(-(r * r) // 2**32) for r in roots] + [((r + 1) ** 2 - 1) // 2**32 for r in roots]
    values = [v for v in values if 2**30 <= v < 2**32]
    u = np.array(values, dtype=np.uint32)
    out = np.empty_like(u)
    c.lib.isqrt_top(c.ffi.cast("const uint32_t *", u.ctypes.data),
                    c.ffi.cast("uint32_t *", out.ctypes.data), len(u))
    expected = [math.isqrt(v << 32) for v in values]
    assert out.tolist() == expected


@pytest.mark.parametrize("form", SQRT_FORMS)
@pytest.mark.parametrize("rounding", ROUNDINGS)
def test_sqrt_is_correctly_rounded(form, rounding, request):
    c = request.getfixturevalue(form)
    rng = np.random.default_rng(1)
    # each leading-zero count, so each normalisation: the ends and the middle of each length
    every_length = [v for b in range(1, 32) for v in (1 << (b - 1), (3 << b) >> 2, (1 << b) - 1)
                    if 0 < v < 2**31]
    a = np.concatenate([EDGES, rng.integers(0, 2**31, 1000), every_length,
                        rng.integers(0, 2**12, 500)])
    for shift in range(34):
        out = run_c(c, "sqrt", a=a, p=shift, rounding=rounding)
        np.testing.assert_array_equal(out, py.sqrt(a, shift, rounding))
        for value, root in zip(a.tolist(), out.tolist(), strict=True):
            n = max(value, 0) << shift
            floor = math.isqrt(n)
            expected = floor + (rounding is Rounding.NEAREST and n - floor * floor > floor)
            assert root == min(expected, 2**31 - 1)


@pytest.mark.parametrize("rounding", ROUNDINGS)
def test_exp2_final_shift_in_words_is_the_64_bit_one(c, rounding):
    """(2^31 + fraction) / 2^k in 32-bit words equals the 64-bit rounding shift, saturated,
    for every k in [1, 62] and fractions over [0, 2^31] (both ends, each power of two and its
    neighbours, random ones)."""
    rng = np.random.default_rng(3)
    powers = [v for b in range(32) for v in ((1 << b) - 1, 1 << b, (1 << b) + 1)]
    fraction = np.array(sorted({v for v in [0, 2**31, 2**31 - 1, *powers,
                                            *rng.integers(0, 2**31 + 1, 2000).tolist()]
                                if 0 <= v <= 2**31}), dtype=np.int64)
    half = rounding is Rounding.NEAREST
    for k in range(1, 63):
        out = run_c(c, "exp2_scale", x=fraction, p=k, rounding=rounding)
        exact = [min((2**31 + int(f) + (2 ** (k - 1) if half else 0)) >> k, 2**31 - 1)
                 for f in fraction]
        assert out.tolist() == exact, k


def test_log_exp_power_edges(c):
    positive = EDGES[EDGES > 0]
    for f in (0, 1, 26, 30, 31):
        np.testing.assert_array_equal(run_c(c, "log2", a=EDGES, p=f), py.log2(EDGES, f))
        np.testing.assert_array_equal(run_c(c, "ln", a=EDGES, p=f), py.ln(EDGES, f))
    for f_x, f_out in ((0, 30), (27, 30), (31, 31), (32, 0), (20, 10)):
        for rounding in ROUNDINGS:
            np.testing.assert_array_equal(
                run_c(c, "exp", a=EDGES, p=f_x, q=f_out, rounding=rounding),
                py.exp(EDGES, f_x, f_out, rounding))
    big = np.array([-(2**63), -(2**63) + 30, -(2**63) + 31, -(2**62), -(2**40), -1, 0, 1,
                    2**40, 2**62, 2**63 - 1], dtype=np.int64)
    for f_y in (0, 30, 31, 56, 62):
        for f_out in (0, 30, 31):
            np.testing.assert_array_equal(run_c(c, "exp2_core", x=big, p=f_y, q=f_out),
                                          py.exp2_core(big, f_y, f_out, Rounding.NEAREST))
    # 2^(-2^63 + 31) is far below any format: 0, not a shift's overflow (as once, in C and twin)
    assert run_c(c, "exp2_core", x=big[2:3], p=0, q=0).tolist() == [0]
    for num, den in ((1, 2), (3, 4), (1, 3), (2, 3), (4, 5), (3, 2)):
        k = py.power_constant(num, den)
        np.testing.assert_array_equal(run_c(c, "power", a=EDGES, p=31, q=31, k=k),
                                      py.power(EDGES, 31, k, 31, Rounding.NEAREST))
    assert np.all(py.log2(EDGES[EDGES <= 0], 31) == -(2**31))
    assert np.all(py.power(EDGES[EDGES <= 0], 31, 2**29, 31, Rounding.NEAREST) == 0)
    np.testing.assert_array_equal(run_c(c, "msb", a=positive), py.msb(positive))


# --- bit for bit, hypothesis ---------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(a=st.lists(I32, min_size=1, max_size=40), b=st.lists(I32, min_size=40, max_size=40),
       s=st.integers(0, 62), shift=st.integers(-32, 62), rounding=st.sampled_from(ROUNDINGS))
def test_arithmetic_kernels_agree(c, a, b, s, shift, rounding):
    a = np.array(a)
    b = np.array(b[: len(a)])
    check_in_range_arithmetic(c, a, b, s, shift, rounding)
    np.testing.assert_array_equal(run_c(c, "minimum", a=a, b=b), py.minimum(a, b))
    np.testing.assert_array_equal(run_c(c, "maximum", a=a, b=b), py.maximum(a, b))
    np.testing.assert_array_equal(run_c(c, "mulhi_round", a=a, b=b), py.mulhi_round(a, b))
    low, high = sorted((int(a[0]), int(b[0])))
    np.testing.assert_array_equal(run_c(c, "clamp", a=a, p=low, q=high),
                                  py.clamp(a, low, high))


@settings(max_examples=300, deadline=None)
@given(a=st.lists(I32, min_size=1, max_size=40), f=st.integers(0, 31),
       f_out=st.integers(0, 31), num=st.integers(1, 15), den=st.integers(8, 8),
       rounding=st.sampled_from(ROUNDINGS))
def test_transcendental_kernels_agree(c, a, f, f_out, num, den, rounding):
    a = np.array(a)
    np.testing.assert_array_equal(run_c(c, "log2", a=a, p=f), py.log2(a, f))
    np.testing.assert_array_equal(run_c(c, "ln", a=a, p=f), py.ln(a, f))
    np.testing.assert_array_equal(run_c(c, "exp", a=a, p=f, q=f_out, rounding=rounding),
                                  py.exp(a, f, f_out, rounding))
    k = py.power_constant(num, den)
    np.testing.assert_array_equal(run_c(c, "power", a=a, p=f, q=f_out, k=k, rounding=rounding),
                                  py.power(a, f, k, f_out, rounding))
    np.testing.assert_array_equal(run_c(c, "sqrt", a=a, p=2 * f_out - f if 0 <= 2 * f_out - f
                                        <= 33 else 0, rounding=rounding),
                                  py.sqrt(a, 2 * f_out - f if 0 <= 2 * f_out - f <= 33 else 0,
                                          rounding))


@settings(max_examples=200, deadline=None)
@given(y=st.lists(st.integers(-(2**63), 2**63 - 1), min_size=1, max_size=40),
       f_y=st.integers(0, 62), f_out=st.integers(0, 31), rounding=st.sampled_from(ROUNDINGS))
def test_exp2_agrees(c, y, f_y, f_out, rounding):
    y = np.array(y, dtype=np.int64)
    np.testing.assert_array_equal(run_c(c, "exp2_core", x=y, p=f_y, q=f_out, rounding=rounding),
                                  py.exp2_core(y, f_y, f_out, rounding))


@pytest.mark.parametrize("f", [31, 17, 0])
def test_transcendental_kernels_agree_densely(c, f):
    """The C and the twins on the dense inputs the accuracy tests measure (the top and the bottom
    of every table bin included), so the errors measured on the twins are the C's."""
    a = _log_uniform_positive(1_000_000)
    np.testing.assert_array_equal(run_c(c, "log2", a=a, p=f), py.log2(a, f))
    np.testing.assert_array_equal(run_c(c, "ln", a=a, p=f), py.ln(a, f))
    k = py.power_constant(1, 3)
    np.testing.assert_array_equal(run_c(c, "power", a=a, p=f, q=20, k=k),
                                  py.power(a, f, k, 20, Rounding.NEAREST))
    y = np.arange(-(2**31), 2**31, 1023, dtype=np.int64)
    np.testing.assert_array_equal(run_c(c, "exp2_core", x=y, p=f, q=31 - f // 2),
                                  py.exp2_core(y, f, 31 - f // 2, Rounding.NEAREST))


# --- accuracy, dense --------------------------------------------------------------------------
@cache  # the same arguments for every case of a test: made once, read only
def _log_uniform_positive(count: int) -> np.ndarray:
    rng = np.random.default_rng(2)
    values = np.exp2(rng.uniform(0, 31, count)).astype(np.int64)
    arguments = np.unique(np.clip(np.concatenate([values, np.arange(1, 5000)]), 1, 2**31 - 1))
    arguments.setflags(write=False)
    return arguments


@pytest.mark.parametrize("f_in", [31, 20, 0])
def test_log2_and_ln_error(f_in):
    a = _log_uniform_positive(2_000_000)
    value = a / 2.0**f_in
    lsb = 2.0**-LOG_FRAC
    log2_error = np.max(np.abs(py.log2(a, f_in) * lsb - np.log2(value))) / lsb
    ln_error = np.max(np.abs(py.ln(a, f_in) * lsb - np.log(value))) / lsb
    assert log2_error <= ERROR_BOUNDS["log2"], log2_error
    assert ln_error <= ERROR_BOUNDS["ln"], ln_error


def test_exp2_error():
    """2^f before the final shift, densely over f in [0, 1) (every 61st s32.30 fraction and 10^6
    random s64.62 ones), in units of 2^-30; then the rounded results on [-1, 1)."""
    rng = np.random.default_rng(3)
    for y, f_y in ((np.arange(0, 2**30, 61, dtype=np.int64), 30),
                   (rng.integers(0, 2**62, 1_000_000, dtype=np.int64), 62)):
        n, value = py.exp2_split(y, f_y)
        assert np.all(n == 0)
        exact = np.exp2(y / 2.0**f_y) * 2.0**31
        assert np.max(np.abs(value - exact)) / 2 <= ERROR_BOUNDS["exp2"]
    y = np.arange(-(2**30), 2**30, 537, dtype=np.int64)  # [-1, 1) in s32.30
    out = py.exp2_core(y, 30, 30, Rounding.NEAREST)
    exact = np.exp2(y / 2.0**30) * 2.0**30
    assert np.max(np.abs(out - exact)) <= ERROR_BOUNDS["exp2"] + 0.5


@pytest.mark.parametrize(("f_x", "f_out"), [(27, 30), (26, 31)])
def test_exp_of_non_positive_arguments(f_x, f_out):
    """The Stribeck curve's exp(-(|v|/V)^delta): arguments from 0 down to -15."""
    x = np.arange(int(-15 * 2**f_x), 1, 997, dtype=np.int64)
    out = py.exp(x, f_x, f_out, Rounding.NEAREST)
    exact = np.exp(x / 2.0**f_x) * 2.0**f_out
    assert np.max(np.abs(out - exact)) <= ERROR_BOUNDS["exp2"] + 1.0


@pytest.mark.parametrize(("num", "den"), [(1, 2), (3, 4), (1, 4), (1, 3), (2, 3), (1, 5),
                                          (4, 5), (3, 2)])
@pytest.mark.parametrize(("f_in", "f_out"), [(31, 31), (0, 20)])
def test_power_error(num, den, f_in, f_out):
    """a in (0, 1) and, where k's rounding weighs most (log2 a up to 31), a in [1, 2^31)."""
    a = _log_uniform_positive(500_000)
    k = py.power_constant(num, den)
    out = py.power(a, f_in, k, f_out, Rounding.NEAREST).astype(np.float64)
    exact = np.minimum((a / 2.0**f_in) ** (num / den) * 2.0**f_out, 2**31 - 1)
    allowed = 0.5 + ERROR_BOUNDS["power"] * 2.0**-30 * exact
    assert np.all(np.abs(out - exact) <= allowed)


def test_power_refuses_exponents_it_cannot_hold():
    with pytest.raises(ValueError, match="2/1"):
        py.power_constant(2, 1)


def test_tables_and_coefficients_are_their_formulas():
    """The committed tables are their formulas rounded (to 60 digits), and the coefficients
    reproduce from the documented fit."""
    import mpmath

    from codegen.fixed import coefficients as k
    mpmath.mp.dps = 60
    bins = k.TABLE_BINS
    inverses = tuple(int(mpmath.nint(2**32 / (1 + (i + mpmath.mpf(0.5)) / bins)))
                     for i in range(bins))
    logs = tuple(int(mpmath.nint(2**30 * mpmath.log(2**32 / mpmath.mpf(v), 2)))
                 for v in k.LOG2_INV_Q32)
    powers = tuple(int(mpmath.nint(2**31 * (2 ** (mpmath.mpf(j) / bins) - 1)))
                   for j in range(bins))
    assert (inverses, logs, powers) == (k.LOG2_INV_Q32, k.LOG2_TABLE_Q30, k.EXP2_TABLE_Q31)
    ln2 = mpmath.log(2)
    assert int(mpmath.nint(ln2 * 2**26)) == k.LN2_HI_Q26
    assert int(mpmath.nint((ln2 * 2**26 - k.LN2_HI_Q26) * 2**26)) == k.LN2_LO_Q52
    assert int(mpmath.nint(ln2 * 2**31)) == k.LN2_Q31
    assert int(mpmath.nint(2**30 / ln2)) == k.LOG2E_Q30
    # m (1/c) - 1 stays inside the fitted range in every bin, so r fits s32.36
    for i, inverse in enumerate(k.LOG2_INV_Q32):
        low = (1 + i / bins) * inverse / 2**32 - 1
        high = (1 + (i + 1) / bins) * inverse / 2**32 - 1
        assert low >= -k.LOG2_REDUCED and high <= k.LOG2_REDUCED < 2**-5
    log2_fit = k.fit_polynomial(lambda r: np.log1p(r) / (r * math.log(2)), -k.LOG2_REDUCED,
                                k.LOG2_REDUCED, k.LOG2_POLY_FRAC)
    exp2_fit = k.fit_polynomial(lambda g: np.expm1(g * math.log(2)) / g, 0.0, 1 / bins,
                                k.EXP2_POLY_FRAC)
    assert max(abs(a - b) for a, b in zip(log2_fit, k.LOG2_POLY, strict=True)) <= 2
    assert max(abs(a - b) for a, b in zip(exp2_fit, k.EXP2_POLY, strict=True)) <= 2
