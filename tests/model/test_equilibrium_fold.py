"""The filters' start at equilibrium is folded once per model structure
(codegen/model/estimators.py, `_equilibrium_inputs`): configurations that differ only in
parameter values, or in the coefficients of a low-pass no later step reads, share one fold,
and each gets the start that folding its own model from scratch gives."""

from __future__ import annotations

import math
from dataclasses import replace

import sympy as sp

from codegen.config import FilterConfig, load_config
from codegen.model import estimators
from codegen.model.blocks import LinearFilter
from codegen.model.estimators import hosm_estimator, sta_estimator
from tests.conftest import ROOT


def _hold():
    config = load_config(ROOT / "examples" / "press" / "machine.toml")
    return replace(config, standstill=replace(config.standstill, mode="hold"))


def _starts(model) -> list[sp.Expr]:
    return [s.initial for s in model.steps if isinstance(s, LinearFilter)]


def _unfolded(model) -> list[sp.Expr]:
    """Every filter's start folded from scratch, as the docstring of _at_equilibrium says."""
    values = {s.symbol: s.initial for s in model.states}
    starts = []
    for step in model.steps:
        if isinstance(step, LinearFilter):
            initial = sp.sympify(step.input).xreplace(values)
            starts.append(initial)
            values[step.output] = initial * sp.Float(step.dc_gain) if initial != 0 else initial
        else:
            values[step.symbol] = sp.sympify(step.expr).xreplace(values)
    return starts


def test_configurations_that_differ_in_values_share_one_fold_with_their_own_start():
    config = _hold()
    wc = 2.0 * math.pi * 5.0
    butterworth = FilterConfig((wc**2,), (1.0, math.sqrt(2.0) * wc, wc**2), "tustin")
    others = [replace(config, sta=replace(config.sta, L=config.sta.L * 1.5,
                                          k1=config.sta.k1 * math.sqrt(1.5),
                                          k2=config.sta.k2 * 1.5)),
              replace(config, filter=butterworth),
              replace(config, plant=replace(config.plant, m=config.plant.m * 2.0))]
    for build in (sta_estimator, hosm_estimator):
        build(config)  # folded now or by an earlier test: the others must add no fold
        before = estimators._equilibrium_inputs.cache_info()
        for other in others:
            model = build(other)
            assert _starts(model) == _unfolded(model)
        after = estimators._equilibrium_inputs.cache_info()
        assert after.misses == before.misses and after.hits == before.hits + len(others)


def test_another_structure_is_folded_on_its_own():
    config = _hold()
    paper = replace(config, standstill=replace(config.standstill, mode="paper"))
    estimators._equilibrium_inputs.cache_clear()
    for build in (sta_estimator, hosm_estimator):
        held, plain = build(config), build(paper)
        assert _starts(held) == _unfolded(held) and _starts(plain) == _unfolded(plain)
    assert estimators._equilibrium_inputs.cache_info().misses == 4
