"""The fixed-point lowering: a step program becomes three-address integer operations.

Every signal gets its own 32-bit format, the tightest that holds its interval: inputs their
declared range, states the range derived from the declared envelope (`analysis`), every other
signal the interval analysis of one step from those, so that no operation can leave its
format for any input (inputs are clamped to their ranges first) and any state inside its
range. A state store is the one place a value can leave its range (the machine left its
envelope): it is held at the range's bound and raises STATE_SATURATED. A value computed in a
branch is computed from operands clamped to the branch's conditions, so that the branch not
taken cannot overflow either. Constants are quantised in the format that keeps their
precision, products are formed in 64 bits, and every right shift rounds as configured. The
C printer and the Python integer model both execute the result.
"""

from __future__ import annotations

import itertools
import math
from collections import ChainMap
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction

import numpy as np
import sympy as sp

from codegen.fixed.analysis import DerivedRange
from codegen.fixed.coefficients import ERROR_BOUNDS
from codegen.fixed.formats import QFormat, Rounding
from codegen.fixed.intervals import (
    BOOLEAN,
    Interval,
    UnboundedError,
    UnsupportedError,
    bound,
    modulus,
    narrow,
    narrowed,
    pieces,
)
from codegen.fixed.kernels import power_constant
from codegen.program import StepProgram
from codegen.program.powers import Cbrt, RootN, Sqrt

#: Fractional bits of the kernels' log results and of sign(), as produced.
LN_FRAC = 26
SIGN_FRAC = 30
#: The coarsest force output accepted: 1/16 N, sixteen times finer than the 1 N RMS that the
#: q31 estimate is to keep from float64.
FORCE_LSB_LIMIT = 2.0**-4
#: A state that tracks an input (initialised from it, as x1_hat tracks x) must resolve the
#: input's declared range to this many bits, or e = x - x1_hat loses its meaning.
TRACKING_BITS = 20
#: A signal's format holds its interval widened by this fraction of its magnitude, so that
#: the value computed (the exact one plus rounding) stays inside it; `emit` checks it does.
FORMAT_SLACK = 2.0**-16
#: The top differentiator state must resolve its per-step change in the sliding mode
#: (Ts k2 for STA, Ts k_N L for HOSM) to this many bits, or the injection loses its effect.
STEP_CHANGE_BITS = 8
#: An own-rounding bound above this many LSBs (the product rule through ln q or |e|^(1/5)
#: near 0) is tightened through one signal, as the error bound always is.
OWN_TIGHTENING_LSBS = 64
#: Exponents below this are clamped to it: e^-64 < 2^-92 is 0 in every 32-bit format.
EXP_FLOOR = -64.0
#: A product's longest right shift (the 64-bit product of two words has 63 bits).
MAX_PRODUCT_SHIFT = 62
#: The shift of a product that keeps only its high word: one instruction (SMMULR) on
#: ARMv7E-M, the cheapest form on every other core.
HIGH_WORD_SHIFT = 32
#: The significant bits a product keeps of its magnitude where its format is coarser than
#: the tightest (for the high word): three fewer than the tightest format's 31, four more
#: than float32's 24 (the error bounds take each product's own rounding as it is).
PRODUCT_PRECISION_BITS = 28
#: Equal pieces of a root signal's interval over which its rounding errors are bounded (the
#: geometric pieces toward zero, where the error rules change fastest, come on top).
EXACT_ROOT_PIECES = 8


def format_for(interval: Interval) -> QFormat:
    """The tightest format that holds `interval` with FORMAT_SLACK to spare."""
    slack = FORMAT_SLACK * interval.magnitude
    return QFormat.for_range(interval.low - slack, interval.high + slack)


class FormatError(ValueError):
    """A signal cannot be held in 32 bits with the precision it needs: what and what to do."""


@dataclass(frozen=True)
class Op:
    """One operation: `target = kind(args)`; fmt None for a boolean result."""

    target: str
    kind: str
    args: tuple
    fmt: QFormat | None


@dataclass(frozen=True)
class Operand:
    """A lowered value: its name, format, interval and error bound.

    `error` bounds |value - exact value|, where exact means real arithmetic on the exact
    inputs and states (the q31 ones being these quantised to nearest), assuming every
    decision of the step (sign, comparison) comes out as in exact arithmetic."""

    name: str
    fmt: QFormat | None
    interval: Interval
    error: float = 0.0
    #: bounds |value - exact value of the same step on the q31 inputs and states as they
    #: are|: this step's own rounding
    own: float = 0.0
    #: an enclosure of the value computed, for any input word and any state in its range:
    #: what the proof that no format overflows needs (None: the interval itself)
    reach: Interval | None = None

    @property
    def reached(self) -> Interval:
        return self.interval if self.reach is None else self.reach


class _OwnErrors(Mapping[str, Operand]):
    """Operands seen with their own rounding as their error, so that the error rules bound
    the own rounding of what is computed from them."""

    def __init__(self, known: Mapping[str, Operand]) -> None:
        self.known = known

    def __getitem__(self, name: str) -> Operand:
        operand = self.known[name]
        return replace(operand, error=operand.own)

    def __iter__(self):
        return iter(self.known)

    def __len__(self) -> int:
        return len(self.known)


@dataclass(frozen=True)
class Decision:
    """A sign or comparison of the step: the operand that holds it and its expression."""

    operand: str
    expr: sp.Basic


@dataclass
class Signal:
    """A signal of the fixed-point program: an input, state or output with its format."""

    name: str
    fmt: QFormat
    interval: Interval
    source: str


@dataclass
class FixedProgram:
    """The lowered estimator: formats of its interface and the op lists of init and step."""

    name: str
    rounding: Rounding
    inputs: list[Signal]
    states: list[Signal]
    outputs: list[Signal]
    flags: list[tuple[str, int, str]]  # (name, bit, meaning)
    init_ops: list[Op] = field(default_factory=list)
    init_states: dict[str, str] = field(default_factory=dict)  # state -> operand name
    step_ops: list[Op] = field(default_factory=list)
    step_outputs: dict[str, str] = field(default_factory=dict)
    step_states: dict[str, str] = field(default_factory=dict)
    step_flags: dict[str, str] = field(default_factory=dict)  # flag name -> boolean operand
    temporaries: list[Signal] = field(default_factory=list)
    #: one-step error bounds of outputs and next states ("out.<name>", "state.<name>"),
    #: valid when every decision comes out as in float64 arithmetic
    step_errors: dict[str, float] = field(default_factory=dict)
    decisions: list[Decision] = field(default_factory=list)

    def op_count(self) -> dict[str, int]:
        counts: dict[str, int] = {}
        for op in self.step_ops:
            counts[op.kind] = counts.get(op.kind, 0) + 1
        return counts


class Lowering:
    """Lowers the expressions of one section (init or step) into `ops`."""

    def __init__(self, rounding: Rounding, env: dict[sp.Symbol, Operand]) -> None:
        self.rounding = rounding
        self.env = dict(env)
        self.ops: list[Op] = []
        self.counter = 0
        self.memo: dict[sp.Basic, Operand] = {}
        self.bounds_env: dict | None = None
        self.bounds_cache: dict = {}
        self.context = "a signal"
        self.by_name: dict[str, Operand] = {o.name: o for o in env.values()}
        self.decisions: list[Decision] = []
        #: the section's named temporaries, for error bounds through one signal
        self.definitions: dict[sp.Symbol, sp.Basic] = {}
        self.op_of: dict[str, Op] = {}
        self.clamps: dict[tuple[str, int, int], Operand] = {}
        #: the comparisons made, by their integer form: a comparison is made once
        self.comparisons: dict[tuple[str, tuple], Operand] = {}
        #: signals a branch narrowed and that get clamped where the branch first uses them
        self.pending: set[sp.Symbol] = set()

    # --- helpers -------------------------------------------------------------------------
    def _name(self) -> str:
        self.counter += 1
        return f"q{self.counter}"

    def emit(self, kind: str, args: tuple, fmt: QFormat | None, interval: Interval,
             target: str | None = None, error: float | None = None,
             own: float | None = None, check: bool = True) -> Operand:
        """Append one op. With `check`, prove that its value fits its format: the interval
        holds the exact value, and the value computed is within its own rounding of it."""
        name = target or self._name()
        op = Op(name, kind, args, fmt)
        self.ops.append(op)
        self.op_of[name] = op
        if error is None:
            error = self._error(kind, args, fmt)
        if own is None:
            own = self._error(kind, args, fmt, _OwnErrors(self.by_name))
        reach = None if fmt is None else _intersect(
            self._reach(op), Interval(interval.low - own, interval.high + own))
        operand = Operand(name, fmt, interval, error, own, reach)
        self.by_name[name] = operand
        if check:
            self.check(operand)
        return operand

    def _reach(self, op: Op) -> Interval:
        """Where the value computed by `op` can be, from where its operands' values can be
        (not their exact values): the op's image of those, widened by its own rounding with
        its operands taken as exact. Unlike `interval` +- `own`, this needs no Lipschitz
        bound, so it stays tight through |e|^(1/5) near e = 0."""
        known = self.by_name
        exact = {n: Operand(n, o.fmt, o.reached) for n, o in known.items()
                 if n in op.args and isinstance(n, str)}
        image = ChainMap(exact, known)
        if op.kind == "const":
            value = op.fmt.to_float(op.args[0])
            return Interval(value, value)
        if op.kind in ("clamp", "store"):
            inner = known[op.args[0]].reached
            low, high = (op.fmt.to_float(op.args[k]) for k in ((1, 2) if op.kind == "clamp"
                                                               else (2, 3)))
            return Interval(min(max(inner.low, low), high), max(min(inner.high, high), low))
        if op.kind in ("ln", "power"):
            inner = known[op.args[0]].reached
            if op.kind == "ln":  # of a word <= 0 the kernel answers its bottom, -32
                floor = known[op.args[0]].fmt.lsb
                bottom = math.log(inner.low) if inner.low >= floor else op.fmt.min_value
                whole = Interval(bottom, math.log(max(inner.high, floor)))
            else:
                exponent = op.args[2] / 2.0**30
                whole = inner.clip(0.0, math.inf).monotone(lambda a: a ** exponent)
        else:
            whole = _op_interval(op, image)
        slack = self._error(op.kind, op.args, op.fmt, image)
        low = whole.low - slack
        if op.kind in ("exp", "abs", "sqrt", "power"):
            low = max(low, 0.0)  # these kernels never return a negative value
        return Interval(low, whole.high + slack)

    @staticmethod
    def _within(operand: Operand, interval: Interval) -> Operand:
        """The operand's reach narrowed by `interval` (the exact value's) +- its own rounding."""
        return replace(operand, reach=_intersect(operand.reached, Interval(
            interval.low - operand.own, interval.high + operand.own)))

    def check(self, operand: Operand) -> None:
        """The proof that an op cannot leave its format (for any input, any state in its
        range), or the error that says the lowering got it wrong."""
        reached = operand.reached
        if not _fits(operand):
            raise FormatError(
                f"{self.context}: {operand.name} in {operand.fmt} can reach "
                f"[{reached.low:.6g}, {reached.high:.6g}], beyond its 32-bit word, and the "
                "lowering cannot prove otherwise; narrow the declared [ranges] that feed it "
                "(if they are physical, this is a bug of codegen/fixed/lower.py: report it)")

    # --- error bounds ----------------------------------------------------------------------
    def _rounding(self, fmt: QFormat | None, shift: int) -> float:
        """The error a right shift into fmt adds: 1/2 LSB (nearest) or 1 LSB (floor)."""
        if fmt is None or shift <= 0:
            return 0.0
        return fmt.lsb * (0.5 if self.rounding is Rounding.NEAREST else 1.0)

    def _error(self, kind: str, args: tuple, fmt: QFormat | None,
               operands: Mapping[str, Operand] | None = None) -> float:
        """The error bound of one operation from its operands' bounds and intervals (those
        of `operands` where given, else the lowering's own)."""
        known = self.by_name if operands is None else operands

        def operand(i: int) -> Operand:
            return known[args[i]]

        def err(i: int) -> float:
            return operand(i).error

        def mag(i: int) -> float:
            return operand(i).interval.magnitude

        if kind in ("copy", "abs", "neg", "clamp"):
            return err(0)
        if kind == "add":
            return err(0) + err(1)
        if kind == "mul":
            return (mag(0) * err(1) + mag(1) * err(0) + err(0) * err(1)
                    + self._rounding(fmt, args[2]))
        if kind in ("requant", "store"):
            return err(0) + self._rounding(fmt, args[1])
        if kind == "sqrt":
            low = operand(0).interval.low
            slope = err(0) / (2 * math.sqrt(low)) if low > 0 else math.inf
            return min(math.sqrt(err(0)), slope) + self._rounding(fmt, 1)
        if kind == "exp":
            top = math.exp(operand(0).interval.high)
            kernel = (ERROR_BOUNDS["exp2"] + 1.0) * 2.0**-30 * top * (1.0 + mag(0))
            return err(0) * top + kernel + self._rounding(fmt, 1)
        if kind == "ln":
            low = max(operand(0).interval.low, operand(0).fmt.lsb)
            return err(0) / low + ERROR_BOUNDS["ln"] * 2.0**-LN_FRAC
        if kind == "power":
            exponent = args[2] / 2.0**30
            low = max(operand(0).interval.low, operand(0).fmt.lsb)
            slope = exponent * low ** (exponent - 1) * err(0)
            top = mag(0) ** exponent
            return (min(err(0) ** exponent, slope) + ERROR_BOUNDS["power"] * 2.0**-30 * top
                    + self._rounding(fmt, 1))
        if kind == "select":
            return max(err(1), err(2))
        return 0.0  # sign (exact when its decision is) and the booleans

    def intervals(self) -> dict[sp.Symbol, Interval]:
        return {s: o.interval for s, o in self.env.items()}

    def lsbs(self) -> dict[sp.Symbol, float]:
        return {s: o.fmt.lsb for s, o in self.env.items() if o.fmt is not None}

    def interval_of(self, expr: sp.Basic) -> Interval:
        if self.bounds_env is not self.env:
            self.bounds_env, self.bounds_cache = self.env, {}
        return bound(expr, self.intervals(), self.lsbs(), self.bounds_cache)

    def to_format(self, operand: Operand, fmt: QFormat, interval: Interval | None = None
                  ) -> Operand:
        """The operand requantised into fmt; `interval`, where given, is the enclosure of the
        expression that fmt was chosen for, tighter than the operand's (which a product's
        factors give), and the caller checks the result once its errors are final."""
        if operand.fmt == fmt:
            return operand
        shift = operand.fmt.frac_bits - fmt.frac_bits
        if self._is_constant(operand.name):  # folded: the constant in the new format
            return self.constant(operand.interval.low, fmt)
        product = self.op_of.get(operand.name)
        if product is not None and product.kind == "mul" and shift > 0 \
                and product.args[2] + shift <= MAX_PRODUCT_SHIFT:
            return self._fused_product(product, shift, fmt, operand, interval)
        if not -32 <= shift <= 62:
            raise FormatError(
                f"{self.context}: a term in {operand.fmt} would need a shift of {shift} bits "
                f"to join {fmt}: the values meeting there span more than 32-bit words carry; "
                "narrow the declared [ranges], or the L or gains that make them so large")
        within = operand.interval if interval is None else _intersect(operand.interval,
                                                                       interval)
        return self.emit("requant", (operand.name, shift), fmt, within,
                         check=interval is None)

    def _fused_product(self, product: Op, shift: int, fmt: QFormat, operand: Operand,
                       interval: Interval | None) -> Operand:
        """A product moved to a coarser format as one product with the longer shift: one
        rounding instead of two (the first product, if nothing else uses it, is dropped as
        dead). A constant factor is requantised so that the shift is 32, the high word
        (SMMULR): its rounding then costs at most 1/4 LSB of the result, since the bits it
        drops are below the result's LSB by the factor's own magnitude."""
        left, right, first_shift = product.args
        total = first_shift + shift
        factors = [self.by_name[left], self.by_name[right]]
        constant = next((f for f in factors if self._is_constant(f.name)), None)
        if constant is not None and total > HIGH_WORD_SHIFT:
            other = factors[1] if constant is factors[0] else factors[0]
            normalised = QFormat(constant.fmt.frac_bits - (total - HIGH_WORD_SHIFT))
            constant = self.constant(constant.interval.low, normalised)
            factors, total = [constant, other], HIGH_WORD_SHIFT
        within = operand.interval if interval is None else _intersect(operand.interval,
                                                                       interval)
        return self.emit("mul", (factors[0].name, factors[1].name, total), fmt, within,
                         check=interval is None)

    def _is_constant(self, name: str) -> bool:
        op = self.op_of.get(name)
        return op is not None and op.kind == "const"

    def store(self, value: Operand, signal: Signal) -> Operand:
        """`value` moved to the signal's format and held inside its range, setting
        STATE_SATURATED where it was outside (only when the machine left its envelope)."""
        low = math.ceil(math.ldexp(signal.interval.low, signal.fmt.frac_bits))
        high = math.floor(math.ldexp(signal.interval.high, signal.fmt.frac_bits))
        shift = value.fmt.frac_bits - signal.fmt.frac_bits
        rounding = self._rounding(signal.fmt, shift)
        # the word stored is an integer of the signal's format: its reach, on that grid
        lowest = math.ceil(math.ldexp(value.reached.low - rounding, signal.fmt.frac_bits))
        highest = math.floor(math.ldexp(value.reached.high + rounding, signal.fmt.frac_bits))
        if low <= lowest and highest <= high:
            moved = self.to_format(value, signal.fmt)
            self.check(moved)
            return moved  # proven inside the range for every input: no hold, no status
        return self.emit("store", (value.name, shift, low, high), signal.fmt, signal.interval)

    def _quantized(self, value: float, fmt: QFormat) -> int:
        """The integer of a constant in fmt; one that fmt cannot hold is a lowering error,
        never a silently saturated constant."""
        integer = fmt.quantize(value, Rounding.NEAREST)
        if abs(fmt.to_float(integer) - value) > fmt.lsb:
            raise FormatError(f"{self.context}: the constant {value:.6g} does not fit {fmt}; "
                              "this is a bug of codegen/fixed/lower.py: report it")
        return integer

    def constant(self, value: float, fmt: QFormat | None = None) -> Operand:
        fmt = fmt or QFormat.for_range(value, value)
        integer = self._quantized(value, fmt)
        error = abs(fmt.to_float(integer) - value)
        return self.emit("const", (integer,), fmt, Interval(value, value), error=error,
                         own=error)

    # --- expressions -------------------------------------------------------------------------
    def lower(self, expr: sp.Basic, target: str | None = None) -> Operand:
        if expr.is_Symbol:
            operand = self.env[expr]
            if expr in self.pending and operand.fmt is not None:
                operand = self.env[expr] = self._clamped(operand)
                self.pending = self.pending - {expr}
            if target is None:
                return operand
            return self.emit("copy", (operand.name,), operand.fmt, operand.interval, target)
        if expr in self.memo and target is None:
            return self.memo[expr]
        operand = self._lower(expr, target)
        self.memo[expr] = operand
        return operand

    def _lower(self, expr: sp.Basic, target: str | None) -> Operand:
        if isinstance(expr, sp.logic.boolalg.Boolean) and not expr.is_Symbol:
            return self._boolean(expr, target)
        interval = self.interval_of(expr)
        fmt = format_for(interval)
        if expr.is_Number:
            integer = self._quantized(float(expr), fmt)
            error = abs(fmt.to_float(integer) - float(expr))
            return self.emit("const", (integer,), fmt, interval, target, error=error,
                             own=error)
        result = self.finish(self._operation(expr, fmt, interval), fmt, target, interval)
        better = self._through_one_signal(expr, result, "error")
        if better is not None and better < result.error:
            result = replace(result, error=better)
        result = self._within(result, interval)
        if result.own > OWN_TIGHTENING_LSBS * result.fmt.lsb:  # worth the one-signal bound
            better = self._through_one_signal(expr, result, "own")
            if better is not None and better < result.own:
                result = self._within(replace(result, own=better), interval)
        self.by_name[result.name] = result
        self.check(result)
        return result

    def _through_one_signal(self, expr: sp.Basic, result: Operand, which: str
                            ) -> float | None:
        """A tighter error bound when expr depends on one signal s only (directly, or
        through this section's temporaries): the modulus of continuity of f at s's error,
        plus f's own rounding with s exact, bounded piece by piece over s's interval. The
        product rule pairs worst cases of factors that occur at different s (q and ln q in
        q (1 - ln q); sqrt|e| and sqrt(sqrt|e|)); this does not. `which` is the bound to
        tighten: "error" (against float64) or "own" (this step's rounding)."""
        forms = [expr]  # as written: conditions on its own signal still narrow
        expanded = expr
        for _ in range(8):
            inner = {sym: self.definitions[sym] for sym in expanded.free_symbols
                     if sym in self.definitions and len(self._root(sym)) == 1}
            if not inner:
                break
            expanded = expanded.xreplace(inner)
            forms.append(expanded)
        bounds = []
        for form in forms:
            if len(form.free_symbols) != 1:
                continue
            signal = next(iter(form.free_symbols))
            operand = self.env.get(signal)
            if operand is None:
                continue
            ops = self._ops_between(operand.name, result.name)
            if ops is None:
                continue
            moved = 0.0
            if getattr(operand, which) > 0.0:
                try:
                    moved = modulus(form, signal, operand.interval, getattr(operand, which),
                                    self.lsbs())
                except UnboundedError:
                    continue  # this form cannot be bounded; the product rule's bound stands
            bounds.append(moved + self._error_with_exact_root(operand, ops, result.name,
                                                              which))
        return min(bounds) if bounds else None

    def _ops_between(self, root: str, result: str) -> list[Op] | None:
        """The ops (in program order) through which `result` depends on `root` alone, or
        None when it also depends on another signal."""
        needed: set[str] = set()
        pending = [result]
        while pending:
            name = pending.pop()
            if name == root or name in needed:
                continue
            op = self.op_of.get(name)
            if op is None:
                return None
            needed.add(name)
            pending.extend(a for a in op.args if isinstance(a, str) and a in self.by_name)
        return [op for op in self.ops if op.target in needed]

    def _error_with_exact_root(self, root: Operand, ops: list[Op], result: str,
                               which: str = "error") -> float:
        """The error of `result` when `root` is exact: the real ops' error rules run again
        over each piece of root's interval, with every interval narrowed to the piece (and
        never wider than its bound over the whole)."""
        worst = 0.0
        for piece in pieces(root.interval, EXACT_ROOT_PIECES):
            local: dict[str, Operand] = {root.name: Operand(root.name, root.fmt, piece)}
            known = ChainMap(local, self.by_name)
            for op in ops:
                whole = self.by_name[op.target]
                narrowed = _intersect(_op_interval(op, known), whole.interval)
                local[op.target] = Operand(op.target, op.fmt, narrowed, 0.0)
                error = self._error(op.kind, op.args, op.fmt, known)
                if op.kind == "const":
                    error = whole.error
                local[op.target] = Operand(op.target, op.fmt, narrowed,
                                           min(error, getattr(whole, which)))
            worst = max(worst, local[result].error)
        return worst

    def _root(self, symbol: sp.Symbol) -> set[sp.Symbol]:
        """The signals a temporary depends on when every single-signal temporary is inlined."""
        expr = self.definitions.get(symbol)
        if expr is None:
            return {symbol}
        roots: set[sp.Symbol] = set()
        for sym in expr.free_symbols:
            inner = self._root(sym)
            roots |= inner if len(inner) == 1 else {sym}
        return roots

    def _operation(self, expr: sp.Basic, fmt: QFormat, interval: Interval) -> Operand:
        """The operation of one node, its result in some format (`_lower` moves it to fmt)."""
        if isinstance(expr, sp.Add):
            return self._sum(expr, fmt, interval)
        if isinstance(expr, sp.Mul):
            return self._product(expr.as_coeff_mul(), fmt, interval)
        if isinstance(expr, sp.Pow) and expr.exp.is_Integer and expr.exp > 1:
            return self._product((sp.Integer(1), (expr.base,) * int(expr.exp)), fmt, interval)
        if isinstance(expr, sp.Abs):
            inner = self.lower(expr.args[0])
            return self.emit("abs", (inner.name,), inner.fmt, interval)
        if isinstance(expr, sp.sign):
            inner = self.lower(expr.args[0])
            result = self.emit("sign", (inner.name, SIGN_FRAC), QFormat(SIGN_FRAC), interval)
            self.decisions.append(Decision(result.name, expr))
            return result
        if isinstance(expr, Sqrt):
            return self._sqrt(expr, fmt, interval)
        if isinstance(expr, Cbrt | RootN):
            n = 3 if isinstance(expr, Cbrt) else int(expr.args[1])
            inner = self._bounded_frac(self.lower(expr.args[0]), 31)
            return self.emit("power", (inner.name, inner.fmt.frac_bits, power_constant(1, n),
                                       fmt.frac_bits), fmt, interval)
        if isinstance(expr, sp.exp):
            inner = self._bounded_frac(self._exp_argument(self.lower(expr.args[0])), 32)
            return self.emit("exp", (inner.name, inner.fmt.frac_bits, fmt.frac_bits), fmt,
                             interval)
        if isinstance(expr, sp.log):
            argument = self.lower(expr.args[0])
            inner = self._bounded_frac(argument, 31)
            if inner is not argument and argument.interval.low > 0:
                # The requantisation can round a positive argument of a few LSB to 0: keep
                # it at least one LSB, as the branch that guards the log promises.
                inner = self.emit("clamp", (inner.name, 1, inner.fmt.max_int), inner.fmt,
                                  inner.interval, error=inner.error + inner.fmt.lsb,
                                  own=inner.own + inner.fmt.lsb)
            return self.emit("ln", (inner.name, inner.fmt.frac_bits), QFormat(LN_FRAC), interval)
        if isinstance(expr, sp.Piecewise):
            return self._select(expr, fmt, interval)
        raise NotImplementedError(
            f"the q31 lowering has no rule for {type(expr).__name__} in {expr}; add one to "
            "codegen/fixed/lower.py (and its C and Python executors)"
        )

    def _exp_argument(self, operand: Operand) -> Operand:
        """An exponent that can fall below EXP_FLOOR, clamped there (at the floor or one LSB
        below): e^y is below 2^-92 there, 0 in every format, so the clamp changes no result,
        and the argument fits a 32-bit word for the kernel however steep the Stribeck curve
        ((|v| / V)^delta). The clamp is 1-Lipschitz, so its error is the operand's."""
        if operand.interval.low >= EXP_FLOOR:
            return operand
        floor = math.floor(math.ldexp(EXP_FLOOR, operand.fmt.frac_bits))
        interval = Interval(operand.fmt.to_float(floor), max(operand.interval.high,
                                                              operand.fmt.to_float(floor)))
        return self.emit("clamp", (operand.name, floor, operand.fmt.max_int), operand.fmt,
                         interval, error=operand.error, own=operand.own)

    def _bounded_frac(self, operand: Operand, most: int) -> Operand:
        """The operand with at most `most` (and at least 0) fractional bits, for a kernel."""
        frac = min(max(operand.fmt.frac_bits, 0), most)
        return self.to_format(operand, QFormat(frac)) if frac != operand.fmt.frac_bits else operand

    def finish(self, operand: Operand, fmt: QFormat, target: str | None,
               interval: Interval) -> Operand:
        """The operand in `fmt` (chosen for the expression's `interval`), under the name
        `target` when one is asked for; unchecked until `_lower` has its final errors. An
        operand coarser than fmt (a high-word product) stays as it is: shifting it left
        would add no bits, only an operation."""
        if operand.fmt is None or operand.fmt.frac_bits >= fmt.frac_bits:
            operand = self.to_format(operand, fmt, interval)
        else:
            fmt = operand.fmt
        if target is None or operand.name == target:
            return operand
        return self.emit("copy", (operand.name,), fmt, operand.interval, target, check=False)

    def _sum(self, expr: sp.Add, fmt: QFormat, interval: Interval) -> Operand:
        """The terms added in one working format that holds every term and every partial
        sum (which can exceed the sum's own interval when terms cancel), then moved to fmt."""
        lowered = [None if arg.is_Number else self.lower(arg) for arg in expr.args]
        spans = [Interval(float(a), float(a)) if o is None else o.interval
                 for a, o in zip(expr.args, lowered, strict=True)]
        partials = list(itertools.accumulate(spans, lambda a, b: a + b))
        work = interval
        for span in [*spans, *partials[:-1]]:
            work = work.hull(span)
        work_fmt = format_for(work)
        coarsest = min((o.fmt for o in lowered if o is not None), default=work_fmt)
        if coarsest.frac_bits < work_fmt.frac_bits and _keeps_precision(coarsest, work):
            work_fmt = coarsest  # the terms come as high words: no left shift to add them
        terms = [self.constant(float(arg), work_fmt) if operand is None
                 else self.to_format(operand, work_fmt)
                 for arg, operand in zip(expr.args, lowered, strict=True)]
        result = terms[0]
        for term, partial in zip(terms[1:], partials[1:], strict=True):
            last = term is terms[-1]
            result = self.emit("add", (result.name, term.name), work_fmt,
                               _intersect(partial, interval) if last else partial)
        return result  # `finish` moves it to fmt, or keeps it where fmt is finer

    def _product(self, coeff_factors: tuple, fmt: QFormat, interval: Interval) -> Operand:
        coefficient, factors = coeff_factors
        negate = coefficient == -1
        operands = [self.lower(f) for f in factors]
        if not negate and coefficient != 1:
            operands.insert(0, self.constant(float(coefficient)))
        result = operands[0]
        for operand in operands[1:]:
            partial = result.interval * operand.interval
            part_fmt = format_for(partial)
            both = result.fmt.frac_bits + operand.fmt.frac_bits
            shift = both - part_fmt.frac_bits
            if shift < 0:  # the exact product already fits: keep all its bits
                part_fmt, shift = QFormat(both), 0
            elif shift < HIGH_WORD_SHIFT and _keeps_precision(QFormat(both - HIGH_WORD_SHIFT),
                                                              partial):
                part_fmt, shift = QFormat(both - HIGH_WORD_SHIFT), HIGH_WORD_SHIFT
            result = self.emit("mul", (result.name, operand.name, shift), part_fmt, partial)
        if negate:
            result = self._negated(result, fmt, interval)
        return result

    def _negated(self, product: Operand, fmt: QFormat, interval: Interval) -> Operand:
        """-product: a product by a constant takes the constant's negation (the same
        product, no negation); otherwise a negation in the product's format where that is
        coarser than fmt (no left shift first)."""
        op = self.op_of.get(product.name)
        if op is not None and op.kind == "mul":
            constant = next((self.by_name[a] for a in op.args[:2] if self._is_constant(a)), None)
            if constant is not None and constant.interval.low != constant.fmt.min_value:
                other = op.args[1] if op.args[0] == constant.name else op.args[0]
                negated = self.constant(-constant.interval.low, constant.fmt)
                return self.emit("mul", (negated.name, other, op.args[2]), product.fmt,
                                 interval)
        if product.fmt.frac_bits > fmt.frac_bits:
            product = self.to_format(product, fmt)
        return self.emit("neg", (product.name,), product.fmt, interval)

    def _sqrt(self, expr: Sqrt, fmt: QFormat, interval: Interval) -> Operand:
        inner = self.lower(expr.args[0])
        g = fmt.frac_bits
        if 2 * g < inner.fmt.frac_bits:
            inner = self.to_format(inner, QFormat(2 * g))
        g = min(g, (33 + inner.fmt.frac_bits) // 2)  # the radicand has 64 bits at most
        return self.emit("sqrt", (inner.name, 2 * g - inner.fmt.frac_bits), QFormat(g),
                         interval)

    def _select(self, expr: sp.Piecewise, fmt: QFormat, interval: Interval) -> Operand:
        """Nested selects. Every branch is computed (straight-line code, as in the integer
        model), each from its operands clamped to where its conditions hold, so that the
        branches not taken stay inside their formats too (log q of a clamped q >= 1 LSB)."""
        branches = []
        outer_env, outer_memo, outer_pending = self.env, self.memo, self.pending
        outer = self.intervals()
        reached = outer
        # Where the signals' computed values can be: a branch none of them takes is left out.
        possible: dict | None = {s: o.reached for s, o in outer_env.items()}
        for value, cond in expr.args:
            if possible is None:
                break  # an earlier condition holds for every value: nothing comes here
            if cond is not sp.true and narrowed(cond, possible, True, self.lsbs()) is None:
                continue  # this condition holds for no value: the branch is never taken
            here = reached if cond is sp.true else narrow(cond, reached, True, self.lsbs())
            self.env = {s: replace(o, interval=here.get(s, o.interval))
                        for s, o in outer_env.items()}
            self.pending = outer_pending | {s for s, o in outer_env.items()
                                            if here.get(s, o.interval) != o.interval}
            outer_names = {o.name: self.by_name[o.name] for o in outer_env.values()}
            self.by_name.update({o.name: o for o in self.env.values()})
            # Operands lowered under narrowed intervals must not serve outside the branch.
            self.memo = outer_memo if here == outer else {}
            operand = (self.constant(float(value), fmt) if value.is_Number
                       else self.to_format(self.lower(value), fmt))
            self.env, self.memo, self.pending = outer_env, outer_memo, outer_pending
            self.by_name.update(outer_names)
            if cond is sp.true:
                branches.append((operand, None))
                break
            possible = narrowed(cond, possible, False, self.lsbs())
            branches.append((operand, None if possible is None else self.lower(cond)))
            reached = narrow(cond, reached, False, self.lsbs())
        result = branches[-1][0]
        for operand, cond in reversed(branches[:-1]):
            result = self.emit("select", (cond.name, operand.name, result.name), fmt, interval)
        return result

    def _clamped(self, operand: Operand) -> Operand:
        """A signal clamped to its interval as a branch narrowed it, where the branch first
        uses it. Clamping never adds error: it is 1-Lipschitz and, when the branch is
        taken, the exact value is inside."""
        interval = operand.interval
        low = math.ceil(math.ldexp(interval.low, operand.fmt.frac_bits))
        high = math.floor(math.ldexp(interval.high, operand.fmt.frac_bits))
        key = (operand.name, low, high)
        if key not in self.clamps:
            self.clamps[key] = self.emit("clamp", (operand.name, low, high), operand.fmt,
                                         interval, error=operand.error, own=operand.own)
        return self.clamps[key]

    # --- booleans --------------------------------------------------------------------------
    def _boolean(self, expr: sp.Basic, target: str | None) -> Operand:
        flag = Interval(0.0, 1.0)
        if isinstance(expr, sp.And | sp.Or):
            args = tuple(self.lower(a).name for a in expr.args)
            return self.emit("and" if isinstance(expr, sp.And) else "or", args, None, flag,
                             target)
        if isinstance(expr, sp.Not):
            return self.emit("not", (self.lower(expr.args[0]).name,), None, flag, target)
        if isinstance(expr, sp.core.relational.Relational):
            return self._compare(expr, target)
        raise NotImplementedError(f"the q31 lowering has no rule for {expr}")

    def _compare(self, expr: sp.core.relational.Relational, target: str | None) -> Operand:
        flag = Interval(0.0, 1.0)
        lhs, rhs, op = expr.lhs, expr.rhs, expr.rel_op
        if lhs.is_Number and not rhs.is_Number:
            lhs, rhs = rhs, lhs
            op = {"<": ">", "<=": ">=", ">": "<", ">=": "<=", "==": "==", "!=": "!="}[op]
        left = self.lower(lhs)
        if rhs.is_Number:
            # x op c on the integer k of x (value k 2^-f), exactly: compare k with c 2^f.
            scaled = Fraction(float(rhs)) * Fraction(2) ** left.fmt.frac_bits
            op, limit = _integer_comparison(op, scaled)
            kind, args = "cmpc", (op, left.name, limit)
        else:
            right = self.lower(rhs)
            kind, args = "cmp", (op, left.name, left.fmt.frac_bits, right.name,
                                 right.fmt.frac_bits)
        known = self.comparisons.get((kind, args))
        if known is not None and target is None:
            return known  # the same words compared the same way: one comparison (p_l < 0)
        result = self.emit(kind, args, None, flag, target)
        self.comparisons[(kind, args)] = result
        self.decisions.append(Decision(result.name, expr))
        return result


def _keeps_precision(fmt: QFormat, interval: Interval) -> bool:
    """The error budget of a product or a sum: a format coarser than the tightest is taken
    (the high word of a product, one instruction; a sum of high words, no shift) only where
    it keeps PRODUCT_PRECISION_BITS of the value's magnitude, as every product of two words
    that use most of their bits does."""
    return fmt.lsb <= interval.magnitude * 2.0**-PRODUCT_PRECISION_BITS


def _fits(operand: Operand) -> bool:
    """Whether every value the operand can take is inside its format."""
    return operand.fmt is None or operand.fmt.holds(operand.reached.low, operand.reached.high)


def _intersect(narrow_part: Interval, whole: Interval) -> Interval:
    """The narrower of two sound enclosures; where they miss each other (an op of a branch
    not taken on this piece), the whole one."""
    low, high = max(narrow_part.low, whole.low), min(narrow_part.high, whole.high)
    return Interval(low, high) if low <= high else whole


def _op_interval(op: Op, known: Mapping[str, Operand]) -> Interval:
    """An enclosure of an op's exact value from its operands' intervals, by the value it
    computes (formats and rounding aside: the error rules account for those)."""
    def arg(i: int) -> Interval:
        return known[op.args[i]].interval

    match op.kind:
        case "const":
            return known[op.target].interval
        case "copy" | "requant" | "store":
            return arg(0)
        case "clamp":
            return _intersect(arg(0), known[op.target].interval)
        case "add":
            return arg(0) + arg(1)
        case "neg":
            return -arg(0)
        case "mul":
            return arg(0) * arg(1)
        case "abs":
            return arg(0).absolute()
        case "sign":
            return arg(0).monotone(lambda a: float(np.sign(a)))
        case "sqrt":
            return arg(0).clip(0.0, math.inf).monotone(math.sqrt)
        case "exp":
            return arg(0).monotone(math.exp)
        case "select":
            return arg(1).hull(arg(2))
        case _:  # ln, power and the booleans: their bound over the whole
            return known[op.target].interval if op.fmt is not None else BOOLEAN


def _integer_comparison(op: str, scaled: Fraction) -> tuple[str, int]:
    """An integer comparison `k op' n` equivalent to `k op scaled` for every integer k."""
    if scaled.denominator == 1:
        return op, int(scaled)
    floor = math.floor(scaled)
    never, always = ("<", -(2**62)), (">", -(2**62))
    return {"<": ("<=", floor), "<=": ("<=", floor), ">": (">", floor), ">=": (">", floor),
            "==": never, "!=": always}[op]


def lower_program(program: StepProgram, rounding: Rounding, inputs: dict[str, Interval],
                  states: Mapping[str, DerivedRange],
                  outputs: Mapping[str, DerivedRange] | None = None) -> FixedProgram:
    """Lower `program` with the given input intervals and derived state ranges; an output
    given a range in `outputs` is held inside it like a state.

    Raises FormatError when a signal cannot be held with the precision it needs."""
    try:
        fixed = _lower_program(program, rounding, inputs, states, outputs or {})
    except UnsupportedError as err:
        raise FormatError(
            f"{program.name}: the q31 target cannot compute this in fixed point ({err}); it "
            "has sqrt, exp, log and powers whose exponents are integers or fractions with a "
            "denominator up to 8: choose values that give such exponents (friction.delta = "
            "1.5, say) or use a float target") from None
    except UnboundedError as err:
        raise FormatError(f"{program.name}: range analysis cannot bound a signal: {err}; "
                          "narrow the declared [ranges]") from None
    for name, expr in program.init.results:
        tracked = [s for s in fixed.inputs if sp.Symbol(s.name, real=True) in expr.free_symbols]
        state = next(s for s in fixed.states if s.name == name)
        for source in tracked:
            needed = (source.interval.high - source.interval.low) * 2.0**-TRACKING_BITS
            if state.fmt.lsb > needed:
                raise FormatError(
                    f"{program.name}: state {name} tracks input {source.name} but its range "
                    f"[{state.interval.low:.4g}, {state.interval.high:.4g}] leaves it "
                    f"{state.fmt} (LSB {state.fmt.lsb:.3g}), coarser than {TRACKING_BITS} bits "
                    f"of {source.name}'s declared range (LSB {needed:.3g}); lower the "
                    "differentiator's L or gains, narrow the declared range, or, for a range "
                    "far from 0, measure the stroke from a reference inside it")
    for state in program.states:
        if state.step_change is None:
            continue
        signal = next(s for s in fixed.states if s.name == state.name)
        needed = state.step_change * 2.0**-STEP_CHANGE_BITS
        if signal.fmt.lsb > needed:
            raise FormatError(
                f"{program.name}: state {state.name} moves by {state.step_change:.3g} a step "
                f"in the sliding mode and needs an LSB of {needed:.3g} ({STEP_CHANGE_BITS} "
                f"bits of it), but its range [{signal.interval.low:.4g}, "
                f"{signal.interval.high:.4g}] leaves it {signal.fmt} (LSB {signal.fmt.lsb:.3g})"
                "; narrow the declared [ranges] (v, a, derivatives) or q31.margin")
    force = next(s for s in fixed.outputs if s.name == "force")
    if force.fmt.lsb > FORCE_LSB_LIMIT:
        needed = math.ceil(math.log2(force.interval.magnitude / FORCE_LSB_LIMIT)) + 1
        raise FormatError(
            f"{program.name}: the force output spans [{force.interval.low:.4g}, "
            f"{force.interval.high:.4g}] N, which needs {needed} bits at an LSB of "
            f"{FORCE_LSB_LIMIT:g} N but gets {force.fmt} (LSB {force.fmt.lsb:g} N) in 32; "
            "declare narrower pressure [ranges] (p_r, p_l), or a narrower ranges.F")
    return fixed


def _lower_program(program: StepProgram, rounding: Rounding, inputs: dict[str, Interval],
                   states: Mapping[str, DerivedRange], outputs: Mapping[str, DerivedRange]
                   ) -> FixedProgram:
    def signal(name: str, interval: Interval, source: str) -> Signal:
        return Signal(name, QFormat.for_range(interval.low, interval.high), interval, source)

    input_signals = [signal(n, inputs[n], "declared range") for n in program.inputs]
    state_signals = [signal(s.name, states[s.name].interval, states[s.name].source)
                     for s in program.states]
    fixed = FixedProgram(program.name, rounding, input_signals, state_signals, [],
                         [(f.name, f.bit, f.meaning) for f in program.flags])
    fixed.flags.append(("STATE_SATURATED", len(program.flags),
                        "a state (or the force estimate) left the range derived from the "
                        "declared envelope and was held at its bound"))
    # Inputs and states start from float64 values quantised to nearest: 1/2 LSB. An input
    # word can be anything (the step clamps it first); a state is inside its range.
    base = {sp.Symbol(s.name, real=True):
            Operand(s.name, s.fmt, s.interval, s.fmt.lsb / 2,
                    reach=Interval(s.fmt.min_value, s.fmt.max_value) if s in input_signals
                    else None)
            for s in [*input_signals, *state_signals]}

    init = Lowering(rounding, {k: v for k, v in base.items() if k.name in program.inputs})
    for symbol, expr in program.init.temporaries:
        init.env[symbol] = init.lower(expr, target=symbol.name)
    for name, expr in program.init.results:
        state = next(s for s in state_signals if s.name == name)
        init.context = f"{program.name}, initial value of state {name}"
        value = init.to_format(init.lower(expr), state.fmt)
        fixed.init_states[name] = value.name
    fixed.init_ops = _live(init.ops, set(fixed.init_states.values()))

    step = Lowering(rounding, base)
    step.definitions = dict(program.step.temporaries)
    for symbol, expr in program.step.temporaries:
        step.context = f"{program.name}, signal {symbol.name}"
        operand = step.lower(expr, target=symbol.name)
        step.env[symbol] = operand
        if operand.fmt is not None:
            fixed.temporaries.append(Signal(symbol.name, operand.fmt, operand.interval,
                                            "interval analysis"))
    for name, expr in program.results("out"):
        step.context = f"{program.name}, output {name}"
        operand = step.lower(expr)
        interval = operand.interval
        out_signal = next((s for s in state_signals if s.name == getattr(expr, "name", "")),
                          None)
        declared = outputs.get(name)
        if out_signal:
            fixed.outputs.append(Signal(name, out_signal.fmt, interval, f"state {out_signal.name}"))
            final = step.to_format(operand, out_signal.fmt)
        elif declared and not (declared.interval.low <= interval.low
                               and interval.high <= declared.interval.high):
            held = signal(name, declared.interval, declared.source)
            fixed.outputs.append(held)
            final = step.store(operand, held)
        else:
            fmt = QFormat.for_range(interval.low, interval.high)
            fixed.outputs.append(Signal(name, fmt, interval, "interval analysis"))
            final = step.to_format(operand, fmt)
        fixed.step_outputs[name] = final.name
        fixed.step_errors[f"out.{name}"] = final.error
    for name, expr in program.results("flag"):
        fixed.step_flags[name] = step.lower(expr).name
    for name, expr in program.results("state"):
        state = next(s for s in state_signals if s.name == name)
        step.context = f"{program.name}, next value of state {name}"
        stored = step.store(step.lower(expr), state)
        fixed.step_states[name] = stored.name
        fixed.step_errors[f"state.{name}"] = stored.error
    results = {*fixed.step_outputs.values(), *fixed.step_states.values(),
               *fixed.step_flags.values()}
    fixed.step_ops, renamed = _named(_live(step.ops, results), results)
    live = {op.target for op in fixed.step_ops}
    fixed.decisions = [replace(d, operand=renamed.get(d.operand, d.operand))
                       for d in step.decisions if renamed.get(d.operand, d.operand) in live]
    return fixed


def _named(ops: list[Op], protected: set[str]) -> tuple[list[Op], dict[str, str]]:
    """The ops with each named signal's own op carrying its name (`e = x_in - x1_hat`
    rather than `q17 = ...; e = q17`): a copy of an op that nothing else reads is dropped
    and the op renamed. `protected` names (inputs, states, results) are never renamed."""
    readers: dict[str, int] = {}
    for op in ops:
        for arg in op.args:
            if isinstance(arg, str):
                readers[arg] = readers.get(arg, 0) + 1
    producers = {op.target for op in ops}
    renamed = {op.args[0]: op.target for op in ops
               if op.kind == "copy" and op.args[0] in producers
               and op.args[0] not in protected and readers.get(op.args[0]) == 1}
    out = []
    for op in ops:
        if op.kind == "copy" and op.args[0] in renamed:
            continue
        args = tuple(renamed.get(a, a) if isinstance(a, str) else a for a in op.args)
        out.append(replace(op, target=renamed.get(op.target, op.target), args=args))
    return out, renamed


def _live(ops: list[Op], results: set[str]) -> list[Op]:
    """The ops that a result depends on, and every store (it may set STATE_SATURATED): what
    a fused product or a proven state leaves unused is not computed."""
    needed = set(results)
    kept = []
    for op in reversed(ops):
        if op.target in needed or op.kind == "store":
            kept.append(op)
            needed.update(a for a in op.args if isinstance(a, str))
    return kept[::-1]
