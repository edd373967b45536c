"""Generated C against the independent float64 reference on the paper scenarios (20 s each).

A sliding-mode loop switches on sign(e), and the HOSM injections |e|^(i/N) have unbounded
gain near e = 0, so in closed loop a rounding difference of one ULP grows (see README,
"Why HOSM is checked per step"). Hence, as DESIGN.md asks, three kinds of check:
closed-loop equality where the loop does not amplify rounding (STA, float64), one step from
the reference state on every sample (tight bounds), and closed-loop statistics.
"""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import OUTPUTS, compiled, model, paper_scenario, reference

SCENARIOS = ["trapezoid", "saw"]
EPS32 = float(np.finfo(np.float32).eps)
EPS64 = float(np.finfo(np.float64).eps)


def _range(values: np.ndarray) -> float:
    return float(np.ptp(values))


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_float64_sta_closed_loop_within_1e9_of_range(scenario):
    ref = reference("sta", scenario)
    out = compiled("float64", "sta").run(paper_scenario(scenario).inputs())
    for field in OUTPUTS:
        expected = ref.outputs[field][:, 0]
        worst = np.max(np.abs(out[field] - expected))
        assert worst <= 1e-9 * _range(expected), (field, worst, _range(expected))
    np.testing.assert_array_equal(out["status"], ref.status[:, 0])


def _one_step(target: str, estimator: str, scenario: str):
    ref = reference(estimator, scenario)
    states = {name: values[:, 0] for name, values in ref.states.items()}
    out, after = compiled(target, estimator).one_step(states, paper_scenario(scenario).inputs())
    return ref, states, out, after


def _injection_differences(estimator: str, scenario: str, states: dict
                           ) -> dict[str, np.ndarray]:
    """How far each field moves because float32 rounds e = x - x1_hat (and so sign(e)).

    e is one exactly rounded subtraction in both types, so numpy gives the C's float32 e
    exactly. Near e = 0, |e|^(k/N) is steep and sign(e) may differ; the fields that the
    injections feed move by the difference of the injection terms of SPEC.md, which this
    evaluates for both values of e.
    """
    x = paper_scenario(scenario).x
    first = "x1_hat" if estimator == "sta" else "z1_hat"
    e64 = x - states[first]
    e32 = (np.float32(x) - states[first].astype(np.float32)).astype(np.float64)
    p = {sym.name: v for sym, v in model(estimator).parameters.items()}

    def diff(term):
        return np.abs(term(e32) - term(e64))

    if estimator == "sta":
        b0 = model("sta").filters[0].b[0]
        sign_term = diff(np.sign)
        return {"acceleration": b0 * p["k2"] * sign_term,
                "force": p["m"] * b0 * p["k2"] * sign_term,
                "x1_hat": p["Ts"] * p["k1"] * diff(lambda e: np.sqrt(np.abs(e)) * np.sign(e)),
                "x2_hat": p["Ts"] * p["k2"] * sign_term, "chi_bar_w1": p["k2"] * sign_term,
                "chi_bar_y1": b0 * p["k2"] * sign_term}
    n = sum(1 for name in states if name.startswith("z"))
    return {f"z{i}_hat": p["Ts"] * p[f"k{i}"] * p["L"] ** (i / n)
            * diff(lambda e, i=i: np.abs(e) ** ((n - i) / n) * np.sign(e))
            for i in range(1, n + 1)}


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_float64_one_step_agrees_to_rounding(estimator, scenario):
    ref, states, out, after = _one_step("float64", estimator, scenario)
    for field in OUTPUTS:
        expected = ref.outputs[field][:, 0]
        worst = np.max(np.abs(out[field] - expected))
        assert worst <= 64 * EPS64 * np.max(np.abs(expected)) + 1e-300, (field, worst)
    for name, values in states.items():
        worst = np.max(np.abs(after[name][:-1] - values[1:]))
        assert worst <= 64 * EPS64 * max(np.max(np.abs(values)), 1.0), (name, worst)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_float64_hosm_closed_loop_statistics(scenario):
    ref = reference("hosm", scenario)
    out = compiled("float64", "hosm").run(paper_scenario(scenario).inputs())
    for field in OUTPUTS:
        diff = out[field] - ref.outputs[field][:, 0]
        rms = np.sqrt(np.mean(diff**2))
        assert rms <= 1e-5 * _range(ref.outputs[field][:, 0]), (field, rms)
    truth = paper_scenario(scenario).truth["F"]
    err_c = np.sqrt(np.mean((out["force"] - truth) ** 2))
    err_ref = np.sqrt(np.mean((ref.outputs["force"][:, 0] - truth) ** 2))
    assert abs(err_c - err_ref) <= 1e-4 * err_ref


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_float32_one_step_error_is_bounded_on_every_sample(estimator, scenario):
    """|float32 - float64| <= 16 eps32 * (magnitude of the terms) + the effect of e's rounding."""
    ref, states, out, after = _one_step("float32", estimator, scenario)
    jumps = _injection_differences(estimator, scenario, states)
    zero = np.zeros(len(paper_scenario(scenario).x))
    data = paper_scenario(scenario)
    params = {s.name: v for s, v in model(estimator).parameters.items()}
    for field in OUTPUTS:
        expected = ref.outputs[field][:, 0]
        scale = max(np.max(np.abs(expected)), 1.0)
        if field == "force":  # u - f - m*chi: the pressure terms are larger than the result
            scale += np.max(params["A"] * (np.abs(data.p_r) + params["n"] * np.abs(data.p_l)))
        allowed = 16 * EPS32 * scale + jumps.get(field, zero)
        excess = np.abs(out[field] - expected) - allowed
        assert np.max(excess) <= 0, (field, int(np.argmax(excess)), np.max(excess))
    for name, values in states.items():
        allowed = 16 * EPS32 * max(np.max(np.abs(values)), 1.0) + jumps.get(name, zero)[:-1]
        excess = np.abs(after[name][:-1] - values[1:]) - allowed
        assert np.max(excess) <= 0, (name, int(np.argmax(excess)), np.max(excess))


@pytest.mark.parametrize("scenario", SCENARIOS)
@pytest.mark.parametrize(("estimator", "rms_limit", "p999_limit"),
                         [("sta", 0.02, 0.05), ("hosm", 0.0005, 0.002)])
def test_float32_closed_loop_force_statistics(estimator, rms_limit, p999_limit, scenario):
    """Limits are fractions of the peak load. STA's friction estimate at standstill depends
    on the exact sequence of velocity sign changes, so its closed-loop spread is larger."""
    scenario_data = paper_scenario(scenario)
    peak = np.max(np.abs(scenario_data.truth["F"]))
    f64 = reference(estimator, scenario).outputs["force"][:, 0]
    f32 = compiled("float32", estimator).run(scenario_data.inputs())["force"]
    diff = np.abs(f32 - f64)
    assert np.sqrt(np.mean(diff**2)) <= rms_limit * peak
    assert np.percentile(diff, 99.9) <= p999_limit * peak
    truth = scenario_data.truth["F"]
    err32 = np.sqrt(np.mean((f32 - truth) ** 2))
    err64 = np.sqrt(np.mean((f64 - truth) ** 2))
    assert err32 <= 1.01 * err64 + 1.0
