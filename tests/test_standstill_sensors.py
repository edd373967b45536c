"""friction.standstill = "hold" on the stroke sensors a configuration can declare (issue 21):
its band and rest detector derive from [sensors], and on stroke sensors of 12, 14, 16 and
18 bits over ranges.x with matching noise (`firmware_sim.world.sensors`), on the press of
examples/press (its duty cycle, long holds, the creep at twice the band), "hold" is never
worse than the paper's semantics, holding or moving (within 2 % or 2 N, whichever is
larger), and from 14 bits up it holds within twice its moving error.

The figures are `codegen.design.score.force_score` of the float64 reference, one batch per
estimator and semantics (`firmware_sim.variants_check.sensor_scores`), the same the bench
prints (section standstill_sensors).
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import numpy as np
import pytest

from codegen.config import load_config
from codegen.design.score import ForceScore
from codegen.model.estimators import (
    REST_TRAVEL_RMS,
    hosm_estimator,
    rest_detector,
    sta_estimator,
    standstill_band,
)
from codegen.model.friction import STROKE_SMOOTHING
from codegen.records.duty_cycle import load_duty_cycle
from codegen.reference import run_reference, run_variants
from firmware_sim.standstill_scenarios import HEAVY_PRESS, creep_scenario
from firmware_sim.variants_check import sensor_scores, varied
from firmware_sim.world.sensors import GRADES, MATCHING_NOISE, with_grade
from tests.conftest import ROOT

PRESS = ROOT / "examples" / "press"
#: The estimators checked: STA, HOSM with eq. (29)'s filter and with "inertia".
ESTIMATORS = ("sta", "hosm", "hosm_inertia")
#: The estimators held to "holding RMS <= 2x moving RMS". With eq. (29) G filters the whole
#: estimate, and its lag on the load changing during a hold stays whatever the friction
#: (README, "The load at standstill": the true friction put in leaves it too).
RATIO_ESTIMATORS = ("sta", "hosm_inertia")


@cache
def _press():
    config = load_config(PRESS / "machine.toml")
    return config, load_duty_cycle(PRESS / "duty_cycle.toml", config)


@cache
def _scores() -> dict[tuple[int, str, str, str], ForceScore]:
    return sensor_scores(*_press())


def _within(hold: float, paper: float) -> bool:
    return hold <= max(1.02 * paper, paper + 2.0)


@pytest.mark.parametrize("estimator", ESTIMATORS)
@pytest.mark.parametrize("bits", GRADES)
def test_hold_is_never_worse_than_the_paper(bits, estimator):
    """On every run, holding and moving RMS of "hold" within 2 % (or 2 N) of the paper's."""
    scores = _scores()
    runs = sorted({run for (b, e, _, run) in scores if (b, e) == (bits, estimator)})
    assert runs == ["creep_2x_band", "duty_cycle", "long_holds"]
    worse = []
    for run in runs:
        paper, hold = (scores[bits, estimator, semantics, run] for semantics in ("paper", "hold"))
        for part in ("holding", "moving"):
            if getattr(paper, part) is None:
                assert getattr(hold, part) is None and run.startswith("creep")
                continue
            if not _within(getattr(hold, part), getattr(paper, part)):
                worse.append((run, part, getattr(paper, part), getattr(hold, part)))
    assert not worse, worse


@pytest.mark.parametrize("estimator", RATIO_ESTIMATORS)
@pytest.mark.parametrize("bits", [bits for bits in GRADES if bits >= 14])
def test_hold_holds_within_twice_its_moving_error(bits, estimator):
    """Holding RMS at most 2x moving RMS on the duty cycle and the long holds."""
    scores = _scores()
    for run in ("duty_cycle", "long_holds"):
        hold = scores[bits, estimator, "hold", run]
        assert hold.holding <= 2.0 * hold.moving, (run, hold.holding, hold.moving)


def test_hold_takes_the_load_at_rest_on_every_grade():
    """What "hold" is for, on the coarsest sensor too: the duty cycle's holding error falls
    from the paper's hundreds of newtons to a tenth of it or less (STA, HOSM "inertia")."""
    scores = _scores()
    for bits in GRADES:
        for estimator in RATIO_ESTIMATORS:
            paper, hold = (scores[bits, estimator, semantics, "duty_cycle"]
                           for semantics in ("paper", "hold"))
            assert paper.holding > 200.0 and hold.holding < 0.1 * paper.holding, (
                bits, estimator, paper.holding, hold.holding)


# --- what the rule derives from [sensors] ----------------------------------------------------

def test_the_travel_and_band_follow_the_stroke_sensor_not_the_stroke():
    """travel = REST_TRAVEL_RMS x the RMS of the reading's error (noise and quantisation)
    after the detector's low-pass; HOSM's band takes eps = sqrt(12) x that RMS before the
    low-pass; neither depends on ranges.x, and STA's band not on the sensor."""
    config, _ = _press()
    for bits in GRADES:
        graded = varied(with_grade(config, bits), "hold")
        step = (config.ranges.x[1] - config.ranges.x[0]) / 2.0**bits
        error = math.hypot(MATCHING_NOISE * step, step / math.sqrt(12.0))
        smoothed = error * math.sqrt(STROKE_SMOOTHING / (2.0 - STROKE_SMOOTHING))
        assert rest_detector(graded).travel == pytest.approx(REST_TRAVEL_RMS * smoothed)
        hc = graded.hosm
        k2 = hc.gains[1]
        expected = 5.0 * graded.Ts * k2 * hc.L ** (2.0 / hc.order) * (
            math.sqrt(12.0) * error) ** ((hc.order - 2.0) / hc.order)
        assert standstill_band(graded, "hosm") == pytest.approx(
            min(expected, graded.friction.V))
        wider = replace(graded, ranges=replace(graded.ranges, x=(-1.0, 2.0)))
        assert rest_detector(wider) == rest_detector(graded)
        assert standstill_band(wider, "hosm") == standstill_band(graded, "hosm")
        assert standstill_band(graded, "sta") == standstill_band(config, "sta")


def test_a_noisier_sensor_widens_the_travel_and_the_window_follows():
    """Twice the noise, a wider travel; the window keeps covering it at a third of the
    finer band (only motion slower than that is taken for rest), at least 2 samples."""
    config, _ = _press()
    hold = varied(config, "hold")
    noisy = replace(hold, sensors=replace(hold.sensors, x_noise=2.0 * hold.sensors.x_noise))
    assert rest_detector(noisy).travel > rest_detector(hold).travel
    for c in (hold, noisy):
        detector = rest_detector(c)
        band = min(standstill_band(c, "sta"), standstill_band(c, "hosm"))
        assert detector.window == max(2, math.ceil(3.0 * detector.travel / (band * c.Ts)))


def test_run_variants_takes_a_column_per_model():
    """The batch behind the figures: models of one structure with different parameters,
    each on its own inputs, give column for column what each gives alone."""
    config, _ = _press()
    runs = [(with_grade(config, bits), speed) for bits, speed in ((12, 0.02), (18, 0.004))]
    data = [creep_scenario(c, speed, 3.0, workload=HEAVY_PRESS) for c, speed in runs]
    for builder in (sta_estimator, hosm_estimator):
        models = [builder(varied(c, "hold")) for c, _ in runs]
        inputs = {k: np.stack([d.inputs()[k] for d in data], axis=1) for k in ("x", "p_r", "p_l")}
        batched = run_variants(models, inputs).outputs["force"]
        for b, (model, d) in enumerate(zip(models, data, strict=True)):
            alone = run_reference(model, d.inputs()).outputs["force"][:, 0]
            np.testing.assert_array_equal(batched[:, b], alone)
    with pytest.raises(ValueError, match="2 columns for 3 models"):
        run_variants([models[0]] * 3, inputs)
