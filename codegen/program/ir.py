"""The step program: the one straight-line representation that every backend prints.

Ordered assignments over named signals: inputs and states are read, temporaries are computed
once (after common subexpression elimination), then outputs, status flags and next states.
Every right-hand side reads the values from before this step's state updates.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp


@dataclass(frozen=True)
class ProgramState:
    name: str
    meaning: str


@dataclass(frozen=True)
class ProgramFlag:
    """A status bit: `bit` is its position, `condition` a boolean expression of the step."""

    name: str
    bit: int
    condition: sp.Basic
    meaning: str


@dataclass(frozen=True)
class Section:
    """Temporaries followed by the named results that use them."""

    temporaries: tuple[tuple[sp.Symbol, sp.Expr], ...]
    results: tuple[tuple[str, sp.Basic], ...]


@dataclass(frozen=True)
class StepProgram:
    """An estimator as straight-line code: `init` sets the states, `step` does one sample."""

    name: str
    description: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[ProgramState, ...]
    flags: tuple[ProgramFlag, ...]
    init: Section  # results: state name -> initial value from the first sample's inputs
    step: Section  # results: "out.<name>", "flag.<name>" and "state.<name>" in that order
    parameters: tuple[tuple[str, float], ...]
    filters: tuple[str, ...] = ()  # one line per linear filter: G(s), method, G(z)

    def results(self, kind: str) -> list[tuple[str, sp.Basic]]:
        """The step's results of one kind ("out", "flag" or "state"), names without the prefix."""
        prefix = f"{kind}."
        return [(k[len(prefix):], v) for k, v in self.step.results if k.startswith(prefix)]
