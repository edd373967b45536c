"""The q31 error budget of `--explain`: one q31 step from the float64 reference state
(quantised to nearest), on every sample of both paper scenarios, stays within the printed
bound of every output and next state, whenever the step's decisions (sign, comparisons)
come out as in float64; and the bound is not loose by more than a factor 10.

Decisions are compared exactly: q31's from the integer model, float64's from the step
program evaluated at the reference state. Where a decision differs (|e| below the rounding
of the inputs, say) the estimate switches as a sliding mode does, and no rounding bound can
hold; those samples are counted, not checked.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest
import sympy as sp

from codegen.fixed.explain import explain
from codegen.fixed.integer_model import IntegerModel
from codegen.generate import fixed_programs
from codegen.model.estimators import build_models
from codegen.program import build_program
from tests.conftest import GENERATED, default_config, paper_scenario, reference

#: Bounds known to be looser than 10x, with the factor measured and why.
#: z1_hat: the rounding inside |e|^(3/4) = sqrt|e| * sqrt(sqrt|e|) near e = 0 is bounded by
#: the product rule, which pairs the inner root's worst case with the outer factor's largest
#: value; they do not occur at the same e.
KNOWN_LOOSE = {("hosm", "state.z1_hat"): 200.0}


@cache
def _programs():
    config = default_config()
    models = build_models(config)
    programs = [build_program(m) for m in models]
    return dict(zip(("sta", "hosm"), zip(programs, fixed_programs(config, models, programs),
                                         strict=True), strict=True))


def _quantize(values: np.ndarray, fmt) -> np.ndarray:
    scaled = np.floor(values * 2.0**fmt.frac_bits + 0.5)
    return np.clip(scaled, fmt.min_int, fmt.max_int).astype(np.int64)


def _float64_decisions(program, fixed, inputs, states) -> dict[str, np.ndarray]:
    env = {sp.Symbol(n, real=True): inputs[n] for n in program.inputs}
    env.update({sp.Symbol(n, real=True): v for n, v in states.items()})
    with np.errstate(all="ignore"):
        for symbol, expr in program.step.temporaries:
            args = sorted(expr.free_symbols, key=lambda s: s.name)
            env[symbol] = sp.lambdify(args, expr, modules="numpy")(*(env[a] for a in args))
        decisions = {}
        for decision in fixed.decisions:
            args = sorted(decision.expr.free_symbols, key=lambda s: s.name)
            decisions[decision.operand] = sp.lambdify(args, decision.expr, modules="numpy")(
                *(env[a] for a in args))
    return decisions


@pytest.mark.parametrize("scenario", ["trapezoid", "saw"])
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_one_step_stays_within_the_printed_budget(estimator, scenario):
    program, fixed = _programs()[estimator]
    data, ref = paper_scenario(scenario), reference(estimator, scenario)
    steps = len(data.x) - 1
    inputs = {k: v[:steps] for k, v in data.inputs().items()}
    states = {s.name: ref.states[s.name][:steps, 0] for s in fixed.states}
    words_in = {s.name: _quantize(inputs[s.name], s.fmt) for s in fixed.inputs}
    words_state = {s.name: _quantize(states[s.name], s.fmt) for s in fixed.states}
    model = IntegerModel(fixed)
    outputs, after, _ = model.step(words_state, words_in)

    mine = model.probe(words_state, words_in, [d.operand for d in fixed.decisions])
    exact = _float64_decisions(program, fixed, inputs, states)
    agree = np.ones(steps, dtype=bool)
    for decision in fixed.decisions:
        if isinstance(decision.expr, sp.sign):
            same = np.sign(mine[decision.operand]) == np.sign(exact[decision.operand])
        else:
            same = np.asarray(mine[decision.operand], bool) == np.asarray(
                exact[decision.operand], bool)
        agree &= np.broadcast_to(same, (steps,))
    assert agree.mean() > 0.8, "decisions differ on too many samples to check the budget"

    formats = {f"out.{s.name}": s.fmt for s in fixed.outputs}
    formats.update({f"state.{s.name}": s.fmt for s in fixed.states})
    for key, budget in fixed.step_errors.items():
        kind, name = key.split(".", 1)
        if kind == "out":
            got, expected = outputs[name], ref.outputs[name][:steps, 0]
        else:
            got, expected = after[name], ref.states[name][1:steps + 1, 0]
        error = np.abs(got * formats[key].lsb - expected)[agree]
        assert np.max(error) <= budget, (key, np.max(error), budget)
        if budget > formats[key].lsb:  # a bound below one LSB cannot be tighter
            limit = KNOWN_LOOSE.get((estimator, key), 10.0)
            assert np.max(error) * limit >= budget, (key, np.max(error), budget)


def test_the_budget_is_in_the_header_and_in_explain():
    _, fixed = _programs()["sta"]
    text = explain(fixed)
    assert "step error" in text and "sign(e)" in text
    header = (GENERATED / "q31" / "sta_observer.h").read_text()
    for key, budget in fixed.step_errors.items():
        assert f"one-step error <= {budget:.3g}" in header, key
