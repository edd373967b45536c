"""The q31 target: the C and the Python integer model agree on every bit of every sample,
and the fixed-point estimates stay close to float64 and to the truth."""

from __future__ import annotations

import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from codegen.cli.generate import main as generate_command
from codegen.config import config_from_dict
from codegen.fixed.integer_model import IntegerModel
from codegen.model.convergence import NOT_CONVERGED_BIT
from codegen.model.estimators import build_models
from codegen.pipeline import fixed_programs, generate
from codegen.program import build_program
from codegen.verify.compare import within_reference
from codegen.verify.directory import Found
from codegen.verify.host import HostRunner
from codegen.verify.metrics import error_metrics
from firmware_sim.runners.harness import build
from firmware_sim.runners.native import run_native
from tests.cli.helpers import in_process
from tests.conftest import GENERATED, compiled, default_config, paper_scenario, reference

ORDERS = {"sta": {}, "sta_floor": {"q31": {"rounding": "floor"}}, "hosm4": {},
          "hosm3": {"hosm": {"order": 3, "L": 60.0}},
          "hosm5": {"hosm": {"order": 5}},
          # an envelope the paper's motions leave (|v| up to 0.21 m/s): states get held
          "sta_narrow": {"ranges": {"v": [-0.05, 0.05]}}}


@cache
def _models(key: str):
    """The models of one configuration's estimator (STA or HOSM)."""
    raw = ORDERS[key]
    config = config_from_dict(raw) if raw else default_config()
    return build_models(config, "sta" if key.startswith("sta") else "hosm")


@cache
def _lowered(key: str, fresh: bool = False):
    """(directory, estimator name, FixedProgram) of one configuration, q31 generated. The
    default configuration's is generated/q31 unless `fresh`: then, like the others, it is
    generated now into a temporary directory (today's templates, not the committed output)."""
    raw = ORDERS[key]
    config = config_from_dict(raw) if raw else default_config()
    which = "sta" if key.startswith("sta") else "hosm"
    models = _models(key)
    fixed = fixed_programs(config, [build_program(m) for m in models])[0]
    if raw or fresh:
        directory = tempfile.mkdtemp(prefix=f"smo-{key}-")
        generate(config, directory, ["q31"], which)
        return f"{directory}/q31", models[0].name, fixed
    return str(GENERATED / "q31"), models[0].name, fixed


def _stress(count: int, lib) -> dict[str, np.ndarray]:
    """Full-scale, out-of-range and constant inputs, as q31 words."""
    rng = np.random.default_rng(7)
    k = np.arange(count)
    x = np.select([k < count // 4, k < count // 2, k < 3 * count // 4],
                  [np.where(k % 400 < 200, 0.0, 0.25), rng.uniform(-0.1, 0.4, count),
                   np.full(count, 0.125)], 0.25 * (k % 2))
    p_r = np.select([k < count // 3, k < 2 * count // 3], [np.full(count, 25e6),
                    rng.uniform(-1e6, 30e6, count)], 0.0)
    p_l = rng.uniform(0.0, 25e6, count)
    words = lib.quantize({"x": x, "p_r": p_r, "p_l": p_l})
    words["x"][:50] = 2**31 - 1  # beyond every declared range
    words["p_l"][-50:] = -(2**31)
    return words


def assert_closed_loop_is_the_integer_models(key: str, directory: str | Path, fixed,
                                             words: dict[str, np.ndarray], label: str) -> None:
    """The C of configuration `key` in `directory` runs `words` in closed loop and reports
    its state after init and after every step. The integer model must give that state at init
    and, from each state the C reached, the same outputs, status and next state: equal at init
    and on every transition, the model's own closed loop is the C's, every output, status bit
    and state word of every sample (by induction over the samples). That is one vectorised
    step of the model instead of a Python loop over the samples (as `verify` checks q31).
    NAME_run, which the other tests use, gives what the reporting loop gives."""
    name = _models(key)[0].name
    runner = HostRunner(Found(_models(key)[0], Path(directory) / f"{name}.h",
                              Path(directory) / f"{name}.c"), [])
    model = IntegerModel(fixed)
    outputs, states = runner.trace(words)
    for field, values in runner.lib.run(words).items():
        np.testing.assert_array_equal(outputs[field], values, err_msg=f"{label} {field}: NAME_run")
    first = model.init({n: v[:1] for n, v in words.items()})
    expected, after, status = model.step(
        {n: states[n][:-1].astype(np.int64) for n in model.states}, words)
    for field in model.outputs:
        np.testing.assert_array_equal(outputs[field], expected[field], err_msg=f"{label} {field}")
    np.testing.assert_array_equal(outputs["status"], status, err_msg=f"{label} status")
    for field in model.states:
        np.testing.assert_array_equal(states[field][:1], first[field],
                                      err_msg=f"{label} {field} after init")
        np.testing.assert_array_equal(states[field][1:], after[field],
                                      err_msg=f"{label} state {field}")


@pytest.mark.parametrize("key", list(ORDERS))
def test_c_and_integer_model_agree_bit_for_bit(key):
    """Both paper scenarios and the stress inputs, each compared as
    `assert_closed_loop_is_the_integer_models` says."""
    directory, name, fixed = _lowered(key)
    lib = build(directory, name)
    runs = [lib.quantize(paper_scenario(s).inputs()) for s in ("trapezoid", "saw")]
    runs.append(_stress(len(runs[0]["x"]), lib))
    for column, run in enumerate(runs):
        assert_closed_loop_is_the_integer_models(key, directory, fixed, run,
                                                 f"{key} run {column}")


def test_stress_sets_the_status_bits_and_keeps_running():
    """Inputs beyond their ranges are clamped and say so; a motion beyond the declared
    envelope (here |v| up to 0.21 m/s against a declared 0.05) holds the velocity estimate at
    its range and says so, and the estimator keeps running (the C and the integer model agree
    on these bits too: test_c_and_integer_model_agree_bit_for_bit)."""
    clamped, saturated = 0x1, 0x2
    lib = compiled("q31", "sta")
    out = lib.run(_stress(20000, lib))
    assert np.any(out["status"] & clamped) and out["status"][30] & clamped
    assert np.all(np.isfinite(lib.to_float(out)["force"]))
    directory, name, fixed = _lowered("sta_narrow")
    narrow = build(directory, name)
    data = paper_scenario("trapezoid")
    out = narrow.run(narrow.quantize(data.inputs()))
    held = (out["status"] & saturated) != 0
    fast = np.abs(data.truth["v"]) > 0.08
    assert held[fast].mean() > 0.5 and not held[np.abs(data.truth["v"]) < 0.02].any()
    x2_high = next(s for s in fixed.states if s.name == "x2_hat").interval.high
    assert np.max(narrow.to_float(out)["velocity"]) <= x2_high


@pytest.mark.parametrize("scenario", ["trapezoid", "saw"])
@pytest.mark.parametrize(("estimator", "rms_limit"), [("hosm", 2.0), ("sta", 4.0)])
def test_closed_loop_against_float64_and_truth(estimator, rms_limit, scenario):
    """HOSM meets the issue's 2 N. STA's goal is 1 N; it measures 2.6-2.9 N, all of it in
    the friction estimate at standstill (next test, and docs/accuracy.md); the limit here
    guards that figure."""
    data = paper_scenario(scenario)
    lib = compiled("q31", estimator)
    out = lib.to_float(lib.run(lib.quantize(data.inputs())))
    f64 = reference(estimator, scenario).outputs["force"][:, 0]
    assert error_metrics(out["force"], f64)["rms"] <= rms_limit
    q31_error = error_metrics(out["force"], data.truth["F"])["rms"]
    f64_error = error_metrics(f64, data.truth["F"])["rms"]
    assert within_reference(q31_error, f64_error)
    assert np.all(out["status"] & ~np.uint32(1 << NOT_CONVERGED_BIT) == 0)


@pytest.mark.parametrize("scenario", ["trapezoid", "saw"])
def test_the_sta_spread_is_the_friction_held_at_exact_zero_velocity(scenario):
    """Why STA misses 1 N against float64. Without the friction estimate, q31 is within
    0.05 N RMS of float64. The friction differs because q31's sums of +-k2 Ts are exact:
    at standstill its velocity estimate returns to exactly 0 on about half the samples, where
    the friction state machine holds its direction; float64's rounded sums almost never do."""
    data = paper_scenario(scenario)
    lib = compiled("q31", "sta")
    words = lib.run(lib.quantize(data.inputs()))
    out = lib.to_float(words)
    ref = reference("sta", scenario).outputs
    without_friction = (out["force"] + out["friction"]
                        - (ref["force"][:, 0] + ref["friction"][:, 0]))
    assert error_metrics(without_friction, 0 * without_friction)["rms"] <= 0.05
    still = data.truth["v"] == 0.0
    assert np.mean(words["velocity"][still] == 0) > 0.4
    assert np.mean(ref["velocity"][still, 0] == 0.0) < 0.01


def test_formats_are_in_the_header():
    header = (GENERATED / "q31" / "sta_observer.h").read_text()
    _, _, fixed = _lowered("sta")
    for signal in [*fixed.inputs, *fixed.outputs, *fixed.states]:
        macro = f"#define STA_OBSERVER_{signal.name.upper()}_FRAC_BITS {signal.fmt.frac_bits}"
        assert macro in header
        assert str(signal.fmt) in header
    assert "STA_OBSERVER_STATUS_STATE_SATURATED" in header


def _generate(tmp_path, *args):
    return in_process(list(args), tmp_path, generate_command)


def test_explain_prints_the_format_table(tmp_path):
    result = _generate(tmp_path, "--target", "q31", "--estimator", "sta", "--explain",
                       "--out", "o")
    assert result.returncode == 0, result.stderr
    for fragment in ("x1_hat", "s32.32", "declared range", "envelope of d^1x/dt^1 + 50%",
                     "z in [-1, 1] by the law", "times l1 gain", "simulated (paper)",
                     "force envelope: [",
                     "interval analysis", "STATE_SATURATED", "operations"):
        assert fragment in result.stdout
    assert _generate(tmp_path, "--target", "float32", "--explain").returncode == 2


@pytest.mark.parametrize(("toml", "fragments"), [
    # inside the configuration's limits, beyond what 32 bits resolve
    ("[ranges]\nF = [-1e9, 1e9]\n", ["force output", "38 bits", "narrower ranges.F"]),
    ("[ranges]\nderivatives = [1e9]\n", ["hosm_observer", "z4_hat", "8 bits",
                                         "narrow the declared [ranges]"]),
])
def test_unholdable_ranges_are_refused_and_nothing_is_written(tmp_path, toml, fragments):
    (tmp_path / "c.toml").write_text(toml)
    result = _generate(tmp_path, "--target", "all", "--config", "c.toml", "--out", "o")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in result.stderr, result.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_stress_inputs_run_clean_under_sanitizers(estimator):
    lib = compiled("q31", estimator)
    words = _stress(6000, lib)
    sanitized = run_native(GENERATED / "q31", lib.name, words)
    for field, values in lib.run(words).items():
        np.testing.assert_array_equal(sanitized[field], values, err_msg=field)
