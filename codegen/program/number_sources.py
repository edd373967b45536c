"""Where each number of a step program came from: the parameter expression it was folded from.

`build_program` folds the model's parameters (A, k2, Ts, ...) into numbers, and sympy then
multiplies and adds them (Ts k2 sign(e) becomes 0.001705 sign(e)). To say which parameters a
number stands for, the model is folded a second time with each parameter replaced by a
`Traced` number: its value, and the expression of parameters it stands for, which every
arithmetic sympy does on it carries along (A n becomes a Traced -0.0007605 standing for
-A*n). Matching values back instead would mislabel (Ts and fr_dt are both 0.0005 s).

The traced fold is checked against the plain one, number for number: the plain fold alone
makes the program, so the printed code does not depend on this module. Its result is a table
from each node of the program that holds a number to what that number stands for
(`Sources`), which the q31 lowering reads where it makes a constant.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping

import sympy as sp
from sympy.core.numbers import Float, Number

#: node -> {value of a number among its arguments: the expressions that number stands for}
Sources = dict[sp.Basic, dict[float, frozenset[sp.Expr]]]


class Coefficient(sp.Symbol):
    """A number of the model that no parameter made but that has a name, such as a filter's
    b0: what a Traced number stands for, dimensionless."""


class Traced(Float):
    """A number folded from parameters that remembers the expression it was folded from
    (`source`). It compares equal only to a Traced of the same source, and hashes so, so that
    sympy's cache never hands one parameter's number to another's of the same value."""

    __slots__ = ("source",)
    source: sp.Expr

    def __new__(cls, value: float | Float, source: sp.Expr) -> Traced:
        number = Float(value)
        obj = Float._new.__func__(cls, number._mpf_, number._prec, zero=False)
        obj.source = sp.sympify(source)
        return obj

    def _hashable_content(self) -> tuple:
        return (*super()._hashable_content(), self.source)

    def __hash__(self) -> int:
        return hash((Float.__hash__(self), self.source))

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Traced):
            return Float.__eq__(self, other) and self.source == other.source
        return Float.__eq__(self, other)

    def __ne__(self, other: object) -> bool:
        return not self == other

    def __neg__(self) -> Traced:
        return Traced(-plain(self), -self.source)

    def __abs__(self) -> Traced:
        return Traced(abs(plain(self)), sp.Abs(self.source))

    def _eval_power(self, expt: sp.Expr) -> sp.Expr | None:
        result = plain(self)._eval_power(plain(expt) if isinstance(expt, Traced) else expt)
        return None if result is None else _traced(result, self.source ** _source(expt))


def plain(number: Float) -> Float:
    """The number alone, without what it stands for."""
    return Float._new(number._mpf_, number._prec, zero=False)


def _source(number: sp.Basic) -> sp.Expr:
    """What a number stands for: a Traced number's source; an integral Float is that integer
    (sympy's own 1.0 of a relation's rearranging says nothing), another number itself."""
    if isinstance(number, Traced):
        return number.source
    if isinstance(number, Float) and float(number).is_integer():
        return sp.Integer(int(number))
    return number


def _traced(result: sp.Basic, source: sp.Expr) -> sp.Basic:
    """A number that Float arithmetic returned, tagged with its source."""
    return Traced(result, source) if isinstance(result, Float) else result


def _arithmetic(name: str, combine: Callable[[sp.Expr, sp.Expr], sp.Expr]) -> Callable:
    """Float's operator `name`, with the source combined where both operands are numbers."""
    base = getattr(Float, name)

    def method(self: Traced, other: object) -> sp.Basic:
        other = sp.sympify(other)
        if not isinstance(other, Number):
            return base(self, other)  # a product or sum with a signal keeps this number
        result = base(plain(self), plain(other) if isinstance(other, Traced) else other)
        if result is NotImplemented:
            return result
        return _traced(result, combine(self.source, _source(other)))

    return method


for _name, _combine in {
    "__mul__": lambda a, b: a * b, "__rmul__": lambda a, b: b * a,
    "__add__": lambda a, b: a + b, "__radd__": lambda a, b: b + a,
    "__sub__": lambda a, b: a - b, "__rsub__": lambda a, b: b - a,
    "__truediv__": lambda a, b: a / b, "__rtruediv__": lambda a, b: b / a,
}.items():
    setattr(Traced, _name, _arithmetic(_name, _combine))


def strip(expr: sp.Basic) -> sp.Basic:
    """The expression with every Traced number a plain one."""
    return expr.xreplace({number: plain(number) for number in expr.atoms(Traced)})


def record(plain_expr: sp.Basic, traced_expr: sp.Basic, sources: Sources) -> None:
    """Add to `sources` what each number of `plain_expr` stands for, read from the same
    position of `traced_expr`, the same expression folded with Traced parameters. Where the
    two differ in structure (never seen; then sympy folded them differently), nothing is
    recorded below that point, and those numbers are printed as plain numbers."""
    if strip(traced_expr) != plain_expr:
        return
    if isinstance(traced_expr, Traced):
        _add(sources, plain_expr, plain_expr, traced_expr.source)  # a bare number
    _record(plain_expr, traced_expr, sources)


def _record(plain_node: sp.Basic, traced_node: sp.Basic, sources: Sources) -> None:
    if plain_node.func != traced_node.func or len(plain_node.args) != len(traced_node.args):
        return
    for plain_arg, traced_arg in zip(plain_node.args, traced_node.args, strict=True):
        if isinstance(traced_arg, Traced):
            if plain_arg.is_Number and float(plain_arg) == float(traced_arg):
                _add(sources, plain_node, plain_arg, traced_arg.source)
        elif traced_arg.args:
            _record(plain_arg, traced_arg, sources)


def _add(sources: Sources, node: sp.Basic, number: sp.Basic, source: sp.Expr) -> None:
    known = sources.setdefault(node, {})
    known[float(number)] = known.get(float(number), frozenset()) | {source}


def carried(exprs: Iterable[sp.Basic], expansions: Mapping[sp.Symbol, sp.Basic],
            sources: Sources) -> Sources:
    """`sources` for the nodes of `exprs`, expressions in which common subexpressions were
    replaced by symbols: each node is looked up as it was before, with `expansions` (symbol ->
    the subexpression it replaced, itself expanded)."""
    found: Sources = {}
    for expr in exprs:
        for node in sp.preorder_traversal(expr):
            if node in found or not (node.is_Number or any(a.is_Number for a in node.args)):
                continue
            before = sources.get(node.xreplace(expansions))
            if before:
                found[node] = before
    return found


def source_of(sources: Mapping[sp.Basic, Mapping[float, frozenset[sp.Expr]]],
              node: sp.Basic, value: float) -> tuple[sp.Expr, ...]:
    """What the number `value` among the arguments of `node` stands for, in print order; a
    number that no parameter made stands for itself."""
    found = sources.get(node, {}).get(float(value))
    return tuple(sorted(found, key=sp.sstr)) if found else (sp.Float(value),)
