"""What each kind of fixed-point operation means, in one record per kind.

A lowered program is a list of `Op`s, `target = kind(args)`, the args a frozen record of the
shape the kind's record names (`MulArgs(left, right, shift)`: a pass reads `args.shift`, and
mypy checks it). Everything that depends on the kind lives in its `OpKind` here, read by every
pass: the Python the integer model runs (`integer_model.py`, over the twins in `kernels.py`),
the enclosure of the exact value and the error rule the lowering proves its formats with
(`lower_section.py`), and the enclosure of the value computed that the overflow proof needs.
A new kind is one new record here and its C spelling in `codegen/targets/q31/spellings.py`
(tests/targets/q31/test_spellings.py: the same keys and shapes).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Generic, Self, TypeVar, cast

import numpy as np

from codegen.fixed.coefficients import ERROR_BOUNDS
from codegen.fixed.formats import QFormat, Rounding
from codegen.fixed.intervals import BOOLEAN, Interval

#: Fractional bits of the kernels' log results and of sign(), as produced.
LN_FRAC = 26
SIGN_FRAC = 30


Name = str
"""An operand's name (in the C printer, where constants are printed where they are used,
its spelling)."""


@dataclass(frozen=True)
class Args:
    """An op's arguments, one frozen record per shape, so that a pass reads `args.shift`
    rather than a position whose meaning depends on the kind. `OPERANDS`: the fields that
    name operands, in the order the error rules number them (`Facts.operand`)."""

    OPERANDS: ClassVar[tuple[str, ...]] = ()

    @functools.cached_property
    def names(self) -> tuple[Name, ...]:
        """The operands' names, in order (kept: the error rules ask for them per piece)."""
        return tuple(getattr(self, f) for f in self.OPERANDS)

    def renamed(self, new: Mapping[Name, Name]) -> Self:
        """The same args with each operand that `new` names replaced."""
        return replace(self, **{f: new.get(getattr(self, f), getattr(self, f))
                                for f in self.OPERANDS})


@dataclass(frozen=True)
class ConstArgs(Args):
    word: int  # the integer of the op's format


@dataclass(frozen=True)
class UnaryArgs(Args):
    """copy, neg, abs, not."""

    x: Name
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class AddArgs(Args):
    left: Name
    right: Name
    OPERANDS: ClassVar[tuple[str, ...]] = ("left", "right")


@dataclass(frozen=True)
class MulArgs(Args):
    left: Name
    right: Name
    shift: int  # the 64-bit product shifted right by this (HIGH_WORD_SHIFT: its high word)
    OPERANDS: ClassVar[tuple[str, ...]] = ("left", "right")


@dataclass(frozen=True)
class RequantArgs(Args):
    x: Name
    shift: int  # right shift into the op's format (negative: left)
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class StoreArgs(Args):
    x: Name
    shift: int  # right shift into the state's format
    low: int  # the state's range, integers of its format
    high: int
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class ClampArgs(Args):
    x: Name
    low: int  # integers of the op's (and the operand's) format
    high: int
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class SignArgs(Args):
    x: Name
    frac: int  # the result's fractional bits: +-1 is 1 << frac
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class SqrtArgs(Args):
    x: Name
    shift: int  # 2g - f: the radicand (frac f) shifted left by this before the root (frac g)
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class ExpArgs(Args):
    x: Name
    frac_in: int
    frac_out: int
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class LnArgs(Args):
    x: Name
    frac_in: int  # the result is in frac LN_FRAC
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class PowerArgs(Args):
    x: Name
    frac_in: int
    exponent: int  # k of the exponent k / 2^30 (`kernels.power_constant`)
    frac_out: int
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class SelectArgs(Args):
    cond: Name
    then: Name
    otherwise: Name
    OPERANDS: ClassVar[tuple[str, ...]] = ("cond", "then", "otherwise")


@dataclass(frozen=True)
class CmpcArgs(Args):
    """x operator word: a word compared with an integer of its own format."""

    operator: str
    x: Name
    word: int
    OPERANDS: ClassVar[tuple[str, ...]] = ("x",)


@dataclass(frozen=True)
class CmpArgs(Args):
    """Two words compared in the finer of their formats."""

    operator: str
    left: Name
    left_frac: int
    right: Name
    right_frac: int
    OPERANDS: ClassVar[tuple[str, ...]] = ("left", "right")


@dataclass(frozen=True)
class TermsArgs(Args):
    """and, or: any number of boolean operands."""

    terms: tuple[Name, ...]

    @functools.cached_property
    def names(self) -> tuple[Name, ...]:
        return self.terms

    def renamed(self, new: Mapping[Name, Name]) -> Self:
        return replace(self, terms=tuple(new.get(t, t) for t in self.terms))


A = TypeVar("A", bound=Args)
A_co = TypeVar("A_co", bound=Args, covariant=True)


@dataclass(frozen=True)
class Op:
    """One operation: `target = kind(args)`; fmt None for a boolean result. The args are
    of the shape the kind's record names (checked here)."""

    target: str
    kind: str
    args: Args
    fmt: QFormat | None

    def __post_init__(self) -> None:
        shape = KINDS[self.kind].args
        if type(self.args) is not shape:
            raise TypeError(f"{self.target} = {self.kind}: args {self.args!r} are not "
                            f"{shape.__name__}")

    @property
    def number(self) -> QFormat:
        """The format of a number result (a boolean has none: asking for it is a bug)."""
        if self.fmt is None:
            raise TypeError(f"{self.target} is a boolean: it has no format")
        return self.fmt

    def args_as(self, shape: type[A]) -> A:
        """The args, which the caller knows to be of `shape` (a TypeError where not)."""
        if not isinstance(self.args, shape):
            raise TypeError(f"{self.target} = {self.kind}: args are not {shape.__name__}")
        return self.args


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
    #: an enclosure of the value computed from the boxes of its operands alone, each op's
    #: image of those, without the relations between operands that `reach` may use: what an
    #: independent non-relational analyser (Frama-C EVA) can prove (None: `reached`)
    box: Interval | None = None

    @property
    def number(self) -> QFormat:
        """The format of a number result (a boolean has none: asking for it is a bug)."""
        if self.fmt is None:
            raise TypeError(f"{self.name} is a boolean: it has no format")
        return self.fmt

    @property
    def reached(self) -> Interval:
        return self.interval if self.reach is None else self.reach

    @property
    def boxed(self) -> Interval:
        return self.reached if self.box is None else self.box


def shift_rounding(rounding: Rounding, fmt: QFormat | None, shift: int) -> float:
    """The error a right shift into fmt adds: 1/2 LSB (nearest) or 1 LSB (floor)."""
    if fmt is None or shift <= 0:
        return 0.0
    return fmt.lsb * (0.5 if rounding is Rounding.NEAREST else 1.0)


class Facts(Generic[A_co]):
    """What a rule may know of one op: its args, format and rounding, and the operands'
    intervals and error bounds (`known`, by name). Operand i is the op's i-th name
    (`Args.names`). It must not be changed once made (not enforced: a plain class with slots,
    since the error analysis makes one for every op over every piece of an interval)."""

    __slots__ = ("known", "op", "rounding")

    def __init__(self, op: Op, known: Mapping[str, Operand], rounding: Rounding) -> None:
        self.op = op
        self.known = known
        self.rounding = rounding

    @property
    def args(self) -> A_co:
        """The op's args, of its kind's shape (`Op` checks it)."""
        return cast(A_co, self.op.args)

    def operand(self, i: int) -> Operand:
        return self.known[self.op.args.names[i]]

    def err(self, i: int) -> float:
        return self.operand(i).error

    def mag(self, i: int) -> float:
        return self.operand(i).interval.magnitude

    def interval(self, i: int) -> Interval:
        return self.operand(i).interval

    def own_interval(self) -> Interval:
        """The op's own interval, as the lowering gave it (for rules that have no better)."""
        return self.known[self.op.target].interval

    def shifted(self, shift: int) -> float:
        return shift_rounding(self.rounding, self.op.fmt, shift)

    def own_error(self) -> float:
        """The op's error rule over these operands."""
        return KINDS[self.op.kind].error(self)


_COMPARE = {"<": "np.less", "<=": "np.less_equal", ">": "np.greater",
            ">=": "np.greater_equal", "==": "np.equal", "!=": "np.not_equal"}


@dataclass(frozen=True)
class OpKind(Generic[A]):
    """One kind of operation.

    args: the shape of its arguments. python: its expression in the integer model (over its
    args' variable names; the C target's spelling is codegen/targets/q31/spellings.py).
    exact: an enclosure of the exact value from the operands' intervals (None: the op's own
    interval). error: its error bound from its operands'. reach: an enclosure of the computed
    value from where the operands' computed values can be, for kinds whose image is not
    `exact` of those (None: `exact` widened by the op's own rounding). nonnegative: the
    kernel never returns a negative value. sets_status: the op may set STATE_SATURATED
    (never dropped as unused). note: what its integer arguments stand for, printed beside
    the C (given the op's format and those of the names), so that a reviewer can check
    bounds and thresholds against the equations."""

    args: type[A]
    python: Callable[[A], str]
    exact: Callable[[Facts[A]], Interval] | None
    error: Callable[[Facts[A]], float]
    reach: Callable[[Facts[A]], Interval] | None = None
    nonnegative: bool = False
    sets_status: bool = False
    note: Callable[[A, QFormat | None, Mapping[str, QFormat]], str] | None = None


def _no_error(_: Facts[Args]) -> float:
    return 0.0  # sign (exact when its decision is) and the booleans


def _first_error(facts: Facts[Args]) -> float:
    return facts.err(0)


def _mul_error(f: Facts[MulArgs]) -> float:
    return (f.mag(0) * f.err(1) + f.mag(1) * f.err(0) + f.err(0) * f.err(1)
            + f.shifted(f.args.shift))


def _sqrt_error(f: Facts[SqrtArgs]) -> float:
    low = f.interval(0).low
    slope = f.err(0) / (2 * math.sqrt(low)) if low > 0 else math.inf
    return min(math.sqrt(f.err(0)), slope) + f.shifted(1)


def _exp_error(f: Facts[ExpArgs]) -> float:
    top = math.exp(f.interval(0).high)
    kernel = (ERROR_BOUNDS["exp2"] + 1.0) * 2.0**-30 * top * (1.0 + f.mag(0))
    return f.err(0) * top + kernel + f.shifted(1)


def _ln_error(f: Facts[LnArgs]) -> float:
    low = max(f.interval(0).low, f.operand(0).number.lsb)
    return f.err(0) / low + ERROR_BOUNDS["ln"] * 2.0**-LN_FRAC


def _power_error(f: Facts[PowerArgs]) -> float:
    exponent = f.args.exponent / 2.0**30
    low = max(f.interval(0).low, f.operand(0).number.lsb)
    slope = exponent * low ** (exponent - 1) * f.err(0)
    top = f.mag(0) ** exponent
    return (min(f.err(0) ** exponent, slope) + ERROR_BOUNDS["power"] * 2.0**-30 * top
            + f.shifted(1))


def _held(f: Facts[StoreArgs | ClampArgs]) -> Interval:
    """The operand's reach held inside [low, high] (integers of the op's format)."""
    inner = f.operand(0).reached
    low, high = (f.op.number.to_float(k) for k in (f.args.low, f.args.high))
    return Interval(min(max(inner.low, low), high), max(min(inner.high, high), low))


def _bounds_note(what: str) -> Callable[[StoreArgs | ClampArgs, QFormat | None,
                                         Mapping[str, QFormat]], str]:
    """'held in [low, high]' of an op whose bounds are integers of its own format."""
    def note(args: StoreArgs | ClampArgs, fmt: QFormat | None, _: Mapping[str, QFormat]
             ) -> str:
        if fmt is None:
            raise TypeError(f"a {what} op must have a format")
        return f"{what} [{fmt.to_float(args.low):.9g}, {fmt.to_float(args.high):.9g}] in {fmt}"
    return note


def _threshold_note(args: CmpcArgs, _: QFormat | None, formats: Mapping[str, QFormat]) -> str:
    """The comparison with its constant as the value it stands for."""
    fmt = formats[args.x]
    return f"{args.x} {args.operator} {fmt.to_float(args.word):.9g} in {fmt}"


def _ln_reach(f: Facts[LnArgs]) -> Interval:
    inner, floor = f.operand(0).reached, f.operand(0).number.lsb
    bottom = math.log(inner.low) if inner.low >= floor else f.op.number.min_value
    slack = f.own_error()  # of a word <= 0 the kernel answers its bottom
    return Interval(bottom - slack, math.log(max(inner.high, floor)) + slack)


def _power_reach(f: Facts[PowerArgs]) -> Interval:
    exponent = f.args.exponent / 2.0**30
    whole = f.operand(0).reached.clip(0.0, math.inf).monotone(lambda a: a ** exponent)
    slack = f.own_error()
    return Interval(max(whole.low - slack, 0.0), whole.high + slack)


def computed_interval(op: Op, image: Mapping[str, Operand], rounding: Rounding) -> Interval:
    """Where the value computed by `op` can be, given `image`: its operands with the
    enclosures of their computed values as their (exact) intervals. The op's image of those,
    widened by its own rounding with its operands taken as exact."""
    kind = KINDS[op.kind]
    facts: Facts[Args] = Facts(op, image, rounding)
    if kind.reach is not None:
        return kind.reach(facts)
    whole = exact_interval(op, image, rounding)
    slack = facts.own_error()
    low = max(whole.low - slack, 0.0) if kind.nonnegative else whole.low - slack
    return Interval(low, whole.high + slack)


def _const_reach(f: Facts[ConstArgs]) -> Interval:
    value = f.op.number.to_float(f.args.word)
    return Interval(value, value)


def _v(name: str) -> str:
    return f"v_{name}"


def _cmp_python(a: CmpArgs) -> str:
    common = max(a.left_frac, a.right_frac)
    return (f"{_COMPARE[a.operator]}(np.int64({_v(a.left)}) << {common - a.left_frac}, "
            f"np.int64({_v(a.right)}) << {common - a.right_frac})")


def _checked(kind: OpKind[A]) -> OpKind[Any]:
    """A record as KINDS holds it: built outside the dict's OpKind[Any], so that mypy infers
    its args' shape from `args` and checks its rules against it."""
    return kind


KINDS: dict[str, OpKind[Any]] = {
    "const": _checked(OpKind(
        ConstArgs, python=lambda a: f"np.int64({a.word})",
        exact=None, error=_no_error, reach=_const_reach)),
    "copy": _checked(OpKind(
        UnaryArgs, python=lambda a: _v(a.x),
        exact=lambda f: f.interval(0), error=_first_error)),
    # proven inside the word: plain int32 arithmetic
    "add": _checked(OpKind(
        AddArgs, python=lambda a: f"k.add({_v(a.left)}, {_v(a.right)})",
        exact=lambda f: f.interval(0) + f.interval(1), error=lambda f: f.err(0) + f.err(1))),
    "neg": _checked(OpKind(
        UnaryArgs, python=lambda a: f"k.neg({_v(a.x)})",
        exact=lambda f: -f.interval(0), error=_first_error)),
    "mul": _checked(OpKind(
        MulArgs, python=lambda a: f"k.mul({_v(a.left)}, {_v(a.right)}, {a.shift}, R)",
        exact=lambda f: f.interval(0) * f.interval(1), error=_mul_error)),
    "requant": _checked(OpKind(
        RequantArgs, python=lambda a: f"k.requant({_v(a.x)}, {a.shift}, R)",
        exact=lambda f: f.interval(0), error=lambda f: f.err(0) + f.shifted(f.args.shift))),
    "store": _checked(OpKind(
        StoreArgs, python=lambda a: f"k.store({_v(a.x)}, {a.shift}, {a.low}, {a.high}, R)",
        exact=lambda f: f.interval(0), error=lambda f: f.err(0) + f.shifted(f.args.shift),
        reach=_held, sets_status=True, note=_bounds_note("held in"))),
    "clamp": _checked(OpKind(
        ClampArgs, python=lambda a: f"k.clamp({_v(a.x)}, {a.low}, {a.high})",
        exact=lambda f: intersect(f.interval(0), f.own_interval()), error=_first_error,
        reach=_held, note=_bounds_note("clamped to"))),
    "abs": _checked(OpKind(
        UnaryArgs, python=lambda a: f"k.abs_sat({_v(a.x)})",
        exact=lambda f: f.interval(0).absolute(), error=_first_error, nonnegative=True)),
    "sign": _checked(OpKind(
        SignArgs, python=lambda a: f"k.sign({_v(a.x)}) * {1 << a.frac}",
        exact=lambda f: f.interval(0).monotone(lambda x: float(np.sign(x))), error=_no_error)),
    "sqrt": _checked(OpKind(
        SqrtArgs, python=lambda a: f"k.sqrt({_v(a.x)}, {a.shift}, R)",
        exact=lambda f: f.interval(0).clip(0.0, math.inf).monotone(math.sqrt),
        error=_sqrt_error, nonnegative=True)),
    "exp": _checked(OpKind(
        ExpArgs, python=lambda a: f"k.exp({_v(a.x)}, {a.frac_in}, {a.frac_out}, R)",
        exact=lambda f: f.interval(0).monotone(math.exp), error=_exp_error, nonnegative=True)),
    "ln": _checked(OpKind(
        LnArgs, python=lambda a: f"k.ln({_v(a.x)}, {a.frac_in})",
        exact=None, error=_ln_error, reach=_ln_reach)),
    "power": _checked(OpKind(
        PowerArgs,
        python=lambda a: f"k.power({_v(a.x)}, {a.frac_in}, {a.exponent}, {a.frac_out}, R)",
        exact=None, error=_power_error, reach=_power_reach, nonnegative=True)),
    "select": _checked(OpKind(
        SelectArgs,
        python=lambda a: f"np.where({_v(a.cond)}, {_v(a.then)}, {_v(a.otherwise)})",
        exact=lambda f: f.interval(1).hull(f.interval(2)),
        error=lambda f: max(f.err(1), f.err(2)))),
    "cmpc": _checked(OpKind(
        CmpcArgs, python=lambda a: f"{_COMPARE[a.operator]}({_v(a.x)}, {a.word})",
        exact=None, error=_no_error, note=_threshold_note)),
    "cmp": _checked(OpKind(CmpArgs, python=_cmp_python, exact=None, error=_no_error)),
    "and": _checked(OpKind(
        TermsArgs, python=lambda a: f"np.logical_and.reduce([{', '.join(map(_v, a.terms))}])",
        exact=None, error=_no_error)),
    "or": _checked(OpKind(
        TermsArgs, python=lambda a: f"np.logical_or.reduce([{', '.join(map(_v, a.terms))}])",
        exact=None, error=_no_error)),
    "not": _checked(OpKind(
        UnaryArgs, python=lambda a: f"np.logical_not({_v(a.x)})",
        exact=None, error=_no_error)),
}


def intersect(narrow_part: Interval, whole: Interval) -> Interval:
    """The narrower of two sound enclosures; where they miss each other (an op of a branch
    not taken on this piece), the whole one."""
    low, high = max(narrow_part.low, whole.low), min(narrow_part.high, whole.high)
    return Interval(low, high) if low <= high else whole


def exact_interval(op: Op, known: Mapping[str, Operand], rounding: Rounding) -> Interval:
    """An enclosure of an op's exact value from its operands' intervals (formats and
    rounding aside: the error rules account for those)."""
    kind = KINDS[op.kind]
    if kind.exact is None:
        return known[op.target].interval if op.fmt is not None else BOOLEAN
    return kind.exact(Facts(op, known, rounding))


def error_bound(op: Op, known: Mapping[str, Operand], rounding: Rounding) -> float:
    """The op's error bound from its operands' (those of `known`)."""
    return KINDS[op.kind].error(Facts(op, known, rounding))
