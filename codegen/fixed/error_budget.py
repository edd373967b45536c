"""The error budget's tighter bound through one signal, and the view of operands that
bounds a step's own rounding: the parts of the error analysis beyond each op's own rule
(those are in `ops.py`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import sympy as sp

from codegen.fixed.formats import Rounding
from codegen.fixed.intervals import UnboundedError, modulus, pieces
from codegen.fixed.ops import Op, Operand, error_bound, exact_interval, intersect

#: An own-rounding bound above this many LSBs (the product rule through ln q or |e|^(1/5)
#: near 0) is tightened through one signal, as the error bound always is.
OWN_TIGHTENING_LSBS = 64
#: Equal pieces of a root signal's interval over which its rounding errors are bounded (the
#: geometric pieces toward zero, where the error rules change fastest, come on top).
EXACT_ROOT_PIECES = 8


class Overlay(dict[str, Operand]):
    """Operands written over `under`: `overlay[name]` reads `under` for a name not written
    (at the speed of a dict for the names written). Only `[]` reads through; `in`, `get`,
    `len` and iteration see the names written alone, and the error rules read by `[]`."""

    def __init__(self, under: Mapping[str, Operand]) -> None:
        super().__init__()
        self.under = under

    def __missing__(self, name: str) -> Operand:
        return self.under[name]


class OwnErrors(Mapping[str, Operand]):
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


class OneSignalBounds:
    """The bound through one signal, for a lowering (`Lowering` mixes it in): it reads the
    section's ops, operands and named temporaries."""

    rounding: Rounding
    env: dict[sp.Symbol, Operand]
    by_name: dict[str, Operand]
    op_of: dict[str, Op]
    ops: list[Op]
    definitions: dict[sp.Symbol, sp.Basic]

    def lsbs(self) -> dict[sp.Symbol, float]:
        return {s: o.fmt.lsb for s, o in self.env.items() if o.fmt is not None}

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
            pending.extend(a for a in op.args.names if a in self.by_name)
        return [op for op in self.ops if op.target in needed]

    def _error_with_exact_root(self, root: Operand, ops: list[Op], result: str,
                               which: str = "error") -> float:
        """The error of `result` when `root` is exact: the real ops' error rules run again
        over each piece of root's interval, with every interval narrowed to the piece (and
        never wider than its bound over the whole)."""
        worst = 0.0
        for piece in pieces(root.interval, EXACT_ROOT_PIECES):
            known = Overlay(self.by_name)
            known[root.name] = Operand(root.name, root.fmt, piece)
            for op in ops:
                whole = self.by_name[op.target]
                # read before this piece writes the op's entry: its own interval is the whole
                narrowed = intersect(exact_interval(op, known, self.rounding), whole.interval)
                # an error rule reads the operands alone; a constant's error is its
                # quantisation, which no rule gives
                error = (whole.error if op.kind == "const"
                         else error_bound(op, known, self.rounding))
                known[op.target] = Operand(op.target, op.fmt, narrowed,
                                           min(error, getattr(whole, which)))
            worst = max(worst, known[result].error)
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
