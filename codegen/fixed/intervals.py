"""Interval arithmetic over step-program expressions: the range every signal can take.

Given intervals for the inputs and states, `bound(expr, env, lsb)` is a sound enclosure of
the expression's value. Inside a Piecewise branch, simple conditions on a signal (x < c,
x >= c, ...) narrow that signal's interval; a strict one moves the end by the signal's LSB
(in fixed point q > 0 means q >= 1 LSB), so log(q) in the branch 0 < q < 1 is bounded. An
expression of one signal that appears several times (q (1 - ln q)) is bounded piecewise over
a subdivision of that signal's interval, which defeats most of interval arithmetic's
overestimate from the repeated variable.
"""

from __future__ import annotations

import contextlib
import functools
import itertools
import math
from collections.abc import Callable

import sympy as sp

from codegen.program.powers import Cbrt, RootN, Sqrt


class Interval:
    """[low, high], a value: equal and hashed by its ends. It must not be changed once made
    (instances are shared, BOOLEAN among them); that is not enforced, since the analysis
    makes millions and a plain class with slots is several times quicker to make than a
    frozen dataclass."""

    __slots__ = ("high", "low")

    def __init__(self, low: float, high: float) -> None:
        if low > high:
            raise ValueError(f"empty interval [{low}, {high}]")
        self.low = low
        self.high = high

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Interval):
            return NotImplemented
        return self.low == other.low and self.high == other.high

    def __hash__(self) -> int:
        return hash((self.low, self.high))

    def __repr__(self) -> str:
        return f"Interval(low={self.low!r}, high={self.high!r})"

    @property
    def magnitude(self) -> float:
        return max(abs(self.low), abs(self.high))

    def hull(self, other: Interval) -> Interval:
        return Interval(min(self.low, other.low), max(self.high, other.high))

    def __add__(self, other: Interval) -> Interval:
        return Interval(self.low + other.low, self.high + other.high)

    def __mul__(self, other: Interval) -> Interval:
        products = (self.low * other.low, self.low * other.high, self.high * other.low,
                    self.high * other.high)
        return Interval(min(products), max(products))

    def __neg__(self) -> Interval:
        return Interval(-self.high, -self.low)

    def power(self, n: int) -> Interval:
        ends = [self.low**n, self.high**n]
        if n % 2 == 0 and self.low < 0 < self.high:
            return Interval(0.0, max(ends))
        return Interval(min(ends), max(ends))

    def absolute(self) -> Interval:
        if self.low >= 0:
            return self
        if self.high <= 0:
            return -self
        return Interval(0.0, self.magnitude)

    def monotone(self, fn) -> Interval:
        return Interval(fn(self.low), fn(self.high))

    def clip(self, low: float, high: float) -> Interval:
        return Interval(min(max(self.low, low), high), max(min(self.high, high), low))


BOOLEAN = Interval(0.0, 1.0)


class UnboundedError(ValueError):
    """An expression whose range analysis cannot bound (e.g. log near 0)."""


class UnsupportedError(UnboundedError):
    """An expression the fixed-point target has no rule for at all (a real-valued power)."""


SUBDIVISIONS = 48


def narrow(cond: sp.Basic, env: dict, truth: bool, lsb: dict) -> dict:
    """env with the signal of a simple condition `s op c` narrowed to where cond == truth
    (as it is where the condition cannot come out so: see `narrowed`)."""
    result = narrowed(cond, env, truth, lsb)
    return env if result is None else result


def narrowed(cond: sp.Basic, env: dict, truth: bool, lsb: dict) -> dict | None:
    """env narrowed to where cond == truth, or None where it never is (a branch that no
    value in env takes). A true And, or a false Or, narrows by each of its parts."""
    if isinstance(cond, sp.And if truth else sp.Or):
        current: dict | None = env
        for part in cond.args:
            current = narrowed(part, current, truth, lsb) if current is not None else None
            if current is None:
                return None
        return current
    if not isinstance(cond, sp.core.relational.Relational):
        return env
    lhs, rhs, op = cond.lhs, cond.rhs, cond.rel_op
    if lhs.is_Number and rhs.is_Symbol:
        lhs, rhs = rhs, lhs
        op = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}[op]
    if not (lhs.is_Symbol and rhs.is_Number and lhs in env):
        return env
    if not truth:
        op = {"<": ">=", "<=": ">", ">": "<=", ">=": "<", "==": "!=", "!=": "=="}[op]
    step = lsb.get(lhs, 0.0)
    now = env[lhs]
    if op in ("<", "<="):
        c = float(rhs) - (step if op == "<" else 0.0)
        within = Interval(now.low, min(now.high, c)) if now.low <= c else None
    elif op in (">", ">="):
        c = float(rhs) + (step if op == ">" else 0.0)
        within = Interval(max(now.low, c), now.high) if now.high >= c else None
    else:
        return env
    return None if within is None else {**env, lhs: within}


def pieces(whole: Interval, linear: int = SUBDIVISIONS) -> list[Interval]:
    """`linear` equal pieces, plus geometric ones toward zero (the low end of a non-negative
    interval, or zero inside one that straddles it)."""
    low, high = whole.low, whole.high
    cuts = {low + (high - low) * k / linear for k in range(linear + 1)}
    if low >= 0:
        cuts |= {low + (high - low) * 2.0**-k for k in range(1, 60)}
    elif high > 0:
        cuts |= {0.0} | {c * 2.0**-k for k in range(1, 60) for c in (low, high)}
    ordered = sorted(cuts)
    return [Interval(a, b) for a, b in itertools.pairwise(ordered) if a < b]


def bound(expr: sp.Basic, env: dict[sp.Symbol, Interval],
          lsb: dict[sp.Symbol, float] | None = None, cache: dict | None = None) -> Interval:
    """A sound interval of `expr`, given intervals of its free symbols (and their LSBs).

    `cache` may carry bounds of subexpressions between calls with the same env and lsb."""
    lsb = lsb or {}
    cache = {} if cache is None else cache
    if expr in cache:
        return cache[expr]
    free = expr.free_symbols
    result = None
    if (isinstance(expr, sp.Add | sp.Mul) and len(free) == 1
            and expr.count(next(iter(free))) > 1):
        symbol = next(iter(free))
        whole = env[symbol]
        if whole.low < whole.high:
            for piece in pieces(whole):
                part = _bound(expr, {**env, symbol: piece}, lsb, None)
                result = part if result is None else result.hull(part)
    if result is None:
        result = _bound(expr, env, lsb, cache)
    cache[expr] = result
    return result


def _bound(expr: sp.Basic, env: dict[sp.Symbol, Interval], lsb: dict,
           cache: dict | None) -> Interval:
    """One node; with cache None (inside a subdivision) nothing is subdivided again."""
    if cache is None:
        return _compiled(expr)(env, lsb)
    return _node(expr, env, lsb,
                 lambda e, here=env: bound(e, here, lsb, cache if here is env else None))


Evaluator = Callable[[dict, dict], Interval]


@functools.lru_cache(maxsize=1 << 16)
def _compiled(expr: sp.Basic) -> Evaluator:
    """`_node` down the whole tree, without subdividing, as one closure per node: a
    subdivision bounds the same expression over dozens of pieces, and walking sympy's tree
    for each piece again is most of the analysis's time. The same operations in the same
    order as `_node`, so the same bounds and the same errors."""
    if expr.is_Symbol:
        return lambda env, lsb: env[expr]
    if expr.is_Number:
        point = Interval(float(expr), float(expr))
        return lambda env, lsb: point
    if isinstance(expr, sp.Add | sp.Mul):
        children = [_compiled(arg) for arg in expr.args]
        start, combine = ((Interval(0.0, 0.0), Interval.__add__) if isinstance(expr, sp.Add)
                          else (Interval(1.0, 1.0), Interval.__mul__))

        def fold(env: dict, lsb: dict) -> Interval:
            result = start
            for child in children:
                result = combine(result, child(env, lsb))
            return result
        return fold
    return lambda env, lsb: _node(expr, env, lsb,
                                  lambda e, here=env: _compiled(e)(here, lsb))


def _node(expr: sp.Basic, env: dict[sp.Symbol, Interval], lsb: dict, sub) -> Interval:
    """The interval of one node from the intervals of its children, given by `sub`."""
    if expr.is_Symbol:
        return env[expr]
    if expr.is_Number:
        value = float(expr)
        return Interval(value, value)
    if isinstance(expr, sp.logic.boolalg.Boolean):
        return BOOLEAN
    if isinstance(expr, sp.Add):
        total = Interval(0.0, 0.0)
        for arg in expr.args:
            total = total + sub(arg)
        return total
    if isinstance(expr, sp.Mul):
        product = Interval(1.0, 1.0)
        for arg in expr.args:
            product = product * sub(arg)
        return product
    if isinstance(expr, sp.Pow) and expr.exp.is_Integer and expr.exp > 0:
        return sub(expr.base).power(int(expr.exp))
    if isinstance(expr, sp.Pow) and expr.exp.is_Rational:
        r = float(expr.exp)
        # Integer powers keep the sign of their base; roots take a non-negative argument.
        base = sub(expr.base) if expr.exp.is_Integer else sub(expr.base).clip(0.0, math.inf)
        if r < 0 and base.low <= 0 <= base.high:
            raise UnboundedError(f"negative power of an argument that reaches 0 in {expr}")
        return Interval(*sorted((base.low**r, base.high**r)))
    if isinstance(expr, sp.Abs):
        return sub(expr.args[0]).absolute()
    if isinstance(expr, sp.sign):
        inner = sub(expr.args[0])
        return Interval(-1.0 if inner.low < 0 else 0.0, 1.0 if inner.high > 0 else 0.0)
    if isinstance(expr, Sqrt):
        return sub(expr.args[0]).clip(0.0, math.inf).monotone(math.sqrt)
    if isinstance(expr, Cbrt):
        return sub(expr.args[0]).monotone(math.cbrt)
    if isinstance(expr, RootN):
        n = int(expr.args[1])
        return sub(expr.args[0]).clip(0.0, math.inf).monotone(lambda v: v ** (1 / n))
    if isinstance(expr, sp.exp):
        inner = sub(expr.args[0])
        if inner.high > 700:
            raise UnboundedError(f"exp of up to {inner.high:g} in {expr}")
        return inner.monotone(math.exp)
    if isinstance(expr, sp.log):
        inner = sub(expr.args[0])
        if inner.low <= 0:
            raise UnboundedError(f"log of an argument that reaches {inner.low:g} in {expr}")
        return inner.monotone(math.log)
    if isinstance(expr, sp.Piecewise):
        result = None
        branch_env: dict | None = env
        for value, cond in expr.args:
            assert branch_env is not None  # the loop stops once no value is left
            here = narrowed(cond, branch_env, True, lsb) if cond is not sp.true else branch_env
            part = None
            if here is not None:  # a branch no value reaches adds nothing
                try:
                    part = sub(value, here)
                except UnboundedError:
                    if cond is sp.true or here is branch_env:
                        raise
            if part is not None:
                result = part if result is None else result.hull(part)
            if cond is not sp.true:
                branch_env = narrowed(cond, branch_env, False, lsb)
                if branch_env is None:
                    break  # no value reaches the branches after this one
        if result is None:
            raise UnboundedError(f"no branch of {expr} can be bounded")
        return result
    raise UnsupportedError(f"range analysis has no rule for {type(expr).__name__} in {expr}")


def modulus(expr: sp.Basic, symbol: sp.Symbol, whole: Interval, error: float,
            lsb: dict) -> float:
    """A bound of |f(s + d) - f(s)| for s, s + d in `whole` and |d| <= error: over each piece
    of a subdivision, the smaller of max |f'| * error and the variation of f over the piece
    widened by `error`. Near zero the variation gives Hoelder bounds (|e|^(3/4) moves by at
    most about error^(3/4)); elsewhere the derivative is tight. sign() is held constant: the
    bound assumes the step's decisions come out as in exact arithmetic."""
    sigma = sp.Symbol("held_sign", real=True)
    held = expr.replace(sp.sign, lambda a: sigma)
    smooth = held.replace(Sqrt, lambda a: sp.Pow(a, sp.Rational(1, 2))).replace(
        Cbrt, lambda a: sp.Pow(a, sp.Rational(1, 3))).replace(
        RootN, lambda a, n: sp.Pow(a, sp.Rational(1, int(n))))
    try:
        slope = sp.Abs(sp.diff(smooth, symbol))
    except (TypeError, ValueError):
        slope = None
    worst = 0.0
    for piece in pieces(whole):
        widened = Interval(max(piece.low - error, whole.low), min(piece.high + error, whole.high))
        env = {symbol: widened, sigma: Interval(-1.0, 1.0)}
        try:
            values = _bound(held, env, lsb, None)
            local = values.high - values.low
        except UnboundedError:
            local = math.inf
        if slope is not None and local > worst:  # else this piece cannot raise the worst
            with contextlib.suppress(UnboundedError):
                local = min(local, _bound(slope, env, lsb, None).high * error)
        worst = max(worst, local)
    return worst
