"""The variants of issue 14 measured against the paper's semantics (`smo-codegen bench`,
sections `standstill`, `standstill_unseen`, `hosm_filter` and `variants_q31`;
docs/beyond_the_paper.md).

- Standstill: every rule of `codegen.model.friction.STANDSTILL_RULES` ("hold" with and
  without its rest detector) against the paper's friction machine, RMS of F_hat - F over the
  holding, moving and reversing samples (`firmware_sim.world.standstill_scenarios.segments`) of
  each scenario; and on runs no rule was tuned on (`standstill_unseen`).
- HOSM filter: eq. (29)'s G on the whole estimate against G on m z3 alone ("inertia"), beside
  STA, on scenarios of varied motion and load, with the project's sensors and with noisier
  pressure sensors (with and without the pressure low-pass).
- q31: each variant's integer model against its float64 reference, both against the truth.
- Sensors: the paper's semantics and "hold" on stroke sensors of 12 to 18 bits
  (`firmware_sim.world.sensors`), the band and travel derived from each, on a machine's
  duty cycle, long holds and creep (`standstill_sensors`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.signal import lfilter

from codegen.config import Config, SensorConfig, load_config
from codegen.design.placement import PRESSURE_CUTOFFS
from codegen.design.score import ForceScore, force_score
from codegen.fixed.integer_model import IntegerModel
from codegen.model.estimators import (
    hosm_estimator,
    rest_detector,
    sta_estimator,
    standstill_band,
)
from codegen.model.friction import (
    STANDSTILL_RULES,
    PaperFriction,
    Standstill,
)
from codegen.model.lowpass_filter import discretise
from codegen.pipeline import fixed_programs
from codegen.program import build_program
from codegen.records.duty_cycle import DutyCycle, load_duty_cycle
from codegen.records.scenario import Scenario
from codegen.reference import run_reference, run_variants
from firmware_sim.runners.harness import quantize
from firmware_sim.world.plant import simulate_duty_cycle
from firmware_sim.world.scenarios import saw_scenario, trapezoid_scenario
from firmware_sim.world.sensors import GRADES, with_grade
from firmware_sim.world.standstill_scenarios import (
    HEAVY_PRESS,
    HOLD_START,
    Workload,
    creep_scenario,
    hard_stop_scenario,
    long_holds_scenario,
    press_scenario,
    segments,
    short_long_scenario,
)

BUILDERS = {"sta": sta_estimator, "hosm": hosm_estimator}

#: The scenarios with holds, by name: (config) -> Scenario.
HOLD_SCENARIOS: dict[str, Callable[[Config], Scenario]] = {
    "press": press_scenario,
    "long_holds_changing": long_holds_scenario,
    "short_long_strokes": short_long_scenario,
    "trapezoid": lambda c: trapezoid_scenario(c, 20.0),
    "saw": lambda c: saw_scenario(c, 20.0),
}

#: Creep speeds, as multiples of the standstill band.
CREEP_MULTIPLES = (2.0, 1.2)

#: The changes of each variant to a configuration: friction.standstill and [hosm] keys.
VARIANTS: dict[str, dict[str, Any]] = {
    "hold": {"standstill": "hold"},
    "inertia": {"filter": "inertia"},
    "hold+inertia": {"standstill": "hold", "filter": "inertia"},
}


def rms(error: np.ndarray, mask: np.ndarray | None = None) -> float:
    """RMS of `error` over `mask` (all samples when None); NaN over no sample."""
    chosen = error if mask is None else error[mask]
    return float(np.sqrt(np.mean(chosen**2))) if chosen.size else float("nan")


def segment_rms(estimate: np.ndarray, scenario: Scenario) -> dict[str, float]:
    """RMS of F_hat - F over all, holding, moving and reversing samples."""
    error = estimate - scenario.truth["F"]
    return {"all": rms(error), **{k: rms(error, m) for k, m in segments(scenario).items()}}


def varied(config: Config, standstill: str = "paper", **hosm: Any) -> Config:
    """`config` with friction.standstill (its band and travel as configured or derived) and
    [hosm] keys changed."""
    return replace(config, standstill=replace(config.standstill, mode=standstill),
                   hosm=replace(config.hosm, **hosm))


def scenarios(config: Config, estimator: str) -> dict[str, Scenario]:
    """The hold scenarios and the creeps at CREEP_MULTIPLES of the estimator's band."""
    made = {name: make(config) for name, make in HOLD_SCENARIOS.items()}
    band = standstill_band(config, estimator)
    for multiple in CREEP_MULTIPLES:
        made[f"creep_{multiple:g}x_band"] = creep_scenario(config, multiple * band)
    return made


def _estimators(config: Config) -> dict[str, tuple[Callable[..., Any], Config]]:
    """STA, HOSM with eq. (29) and HOSM with "inertia": builder and configuration."""
    return {"sta": (sta_estimator, config), "hosm": (hosm_estimator, config),
            "hosm_inertia": (hosm_estimator, varied(config, filter="inertia"))}


def standstill_rules(config: Config, estimator: str) -> dict[str, Standstill | None]:
    """The paper's machine (None) and each rule with the estimator's band: "hold" as
    friction.standstill = "hold" computes it (band and rest detector), "hold_band_only"
    without the detector, and the other candidates."""
    band = standstill_band(config, estimator)
    rules: dict[str, Standstill | None] = {
        "paper": None, "hold": Standstill("hold", band, rest_detector(config)),
        "hold_band_only": Standstill("hold", band)}
    return rules | {rule: Standstill(rule, band) for rule in STANDSTILL_RULES if rule != "hold"}


def _rule_figures(model: Any, name: str, scenario: Scenario) -> dict[str, float]:
    """RMS by segment; for runs with holds the goal's ratio holding / moving and the largest
    |v_hat| from HOLD_START[1] into the holds on."""
    outputs = run_reference(model, scenario.inputs()).outputs
    figures = segment_rms(outputs["force"][:, 0], scenario)
    if not name.startswith("creep"):
        figures["holding_over_moving"] = figures["holding"] / figures["moving"]
        settled = segments(scenario)[f"holding_after_{HOLD_START[1] * 1e3:g}ms"]
        figures["settled_speed_max_m_per_s"] = float(np.max(np.abs(outputs["velocity"]
                                                                   [settled, 0])))
    return figures


def standstill(config: Config) -> dict[str, Any]:
    """Per estimator (HOSM with eq. 29 and with "inertia"), rule (and the paper's machine)
    and scenario: RMS by segment, the goal's ratio holding / moving, and the largest |v_hat|
    from HOLD_START[1] into the holds on (the chattering at rest the band must hold). For
    eq. (29) also its floor: the estimate with the true friction (`true_friction_floor`)."""
    table: dict[str, Any] = {}
    for label, (builder, base) in _estimators(config).items():
        kind = "sta" if label == "sta" else "hosm"
        table[f"{label}/band_m_per_s"] = standstill_band(base, kind)
        runs = scenarios(base, kind)
        for rule, choice in standstill_rules(base, kind).items():
            model = builder(base, PaperFriction(base.friction, standstill=choice))
            for name, scenario in runs.items():
                table[f"{label}/{rule}/{name}"] = _rule_figures(model, name, scenario)
    detector = rest_detector(config)
    table["rest_detector"] = {"travel_m": detector.travel, "window_samples": detector.window}
    for name, scenario in scenarios(config, "hosm").items():
        if not name.startswith("creep"):
            table[f"hosm/true_friction/{name}"] = true_friction_floor(config, scenario)
    return table


def true_friction_floor(config: Config, scenario: Scenario) -> dict[str, float]:
    """Eq. (29) with the true friction, G[u - f - m z3] (z3 of the reference, f of the
    truth, G by scipy): what no friction rule can beat, RMS by segment and holding / moving."""
    outputs = run_reference(hosm_estimator(config), scenario.inputs()).outputs
    plant = config.plant
    u = plant.A * (scenario.p_r - plant.n * scenario.p_l)
    b, a = discretise(config.filter, config.Ts)
    estimate = lfilter(b, a, u - scenario.truth["f"] - plant.m * outputs["acceleration"][:, 0])
    figures = segment_rms(estimate, scenario)
    figures["holding_over_moving"] = figures["holding"] / figures["moving"]
    return figures


#: Runs that no rule or band was tuned on: a hard stop from 0.8 m/s, other sampling rates
#: (with the creep at twice the band there) and a heavier moving mass. Each is
#: (configuration change, scenario maker taking the changed configuration and the estimator).
UNSEEN: dict[str, tuple[Callable[[Config], Config], Callable[[Config, str], Scenario]]] = {
    "hard_stops": (lambda c: c, lambda c, e: hard_stop_scenario(c)),
    "short_long_500Hz": (lambda c: replace(c, fs=500.0), lambda c, e: short_long_scenario(c)),
    "creep_2x_band_500Hz": (lambda c: replace(c, fs=500.0),
                            lambda c, e: creep_scenario(c, 2.0 * standstill_band(c, e))),
    "short_long_5kHz": (lambda c: replace(c, fs=5000.0),
                        lambda c, e: short_long_scenario(c, duration=7.0)),
    "creep_2x_band_5kHz": (lambda c: replace(c, fs=5000.0),
                           lambda c, e: creep_scenario(c, 2.0 * standstill_band(c, e))),
    "press_m_40kg": (lambda c: replace(c, plant=replace(c.plant, m=40.0)),
                     lambda c, e: press_scenario(c)),
}


def standstill_unseen(config: Config) -> dict[str, Any]:
    """The paper's machine, "hold" and "hold" without its rest detector on the UNSEEN runs,
    per estimator: RMS by segment and holding / moving."""
    table: dict[str, Any] = {}
    for run, (change, make) in UNSEEN.items():
        changed = change(config)
        for label, (builder, base) in _estimators(changed).items():
            kind = "sta" if label == "sta" else "hosm"
            scenario = make(base, kind)
            rules = standstill_rules(base, kind)
            for rule in ("paper", "hold", "hold_band_only"):
                model = builder(base, PaperFriction(base.friction, standstill=rules[rule]))
                table[f"{label}/{rule}/{run}"] = _rule_figures(model, run, scenario)
    return table


#: How much noisier than the project's (firmware_sim.world.scenarios.SensorConfig) the pressure
#: sensors of the noisy runs are: the saw ten times, the press (slow loads) a hundred.
NOISIER = {"saw": 10.0, "press": 100.0}


def noisy_scenarios(config: Config) -> dict[str, Scenario]:
    """The saw and the press with noisier pressure sensors (NOISIER)."""
    def sensors(kind: str) -> SensorConfig:
        return SensorConfig(p_noise=SensorConfig().p_noise * NOISIER[kind])

    return {f"saw_p_noise_x{NOISIER['saw']:g}": saw_scenario(config, 20.0,
                                                             sensors=sensors("saw")),
            f"press_p_noise_x{NOISIER['press']:g}": press_scenario(config,
                                                                   sensors=sensors("press"))}


def hosm_filter(config: Config) -> dict[str, Any]:
    """Per scenario: RMS of F_hat - F (all and moving) for HOSM with eq. (29), HOSM with
    "inertia" and STA; the ratio eq. (29) / inertia; on the noisy-pressure saw, the pressure
    low-pass (order 2) over PRESSURE_CUTOFFS too."""
    runs = {name: make(config) for name, make in HOLD_SCENARIOS.items()}
    noisy = noisy_scenarios(config)
    runs |= noisy
    estimators = {"hosm_estimate": hosm_estimator(config),
                  "hosm_inertia": hosm_estimator(varied(config, filter="inertia")),
                  "sta": sta_estimator(config)}
    table: dict[str, Any] = {}
    for name, scenario in runs.items():
        peak = float(np.max(np.abs(scenario.truth["F"])))
        row: dict[str, float] = {}
        for label, model in estimators.items():
            figures = segment_rms(run_reference(model, scenario.inputs()).outputs["force"]
                                  [:, 0], scenario)
            row[f"{label}_rms"] = figures["all"]
            row[f"{label}_rms_moving"] = figures["moving"]
            row[f"{label}_rms_over_peak"] = figures["all"] / peak
        row["estimate_over_inertia"] = row["hosm_estimate_rms"] / row["hosm_inertia_rms"]
        row["inertia_over_sta"] = row["hosm_inertia_rms"] / row["sta_rms"]
        table[name] = row
    for cutoff in PRESSURE_CUTOFFS:
        model = hosm_estimator(varied(config, filter="inertia", pressure_filter_order=2,
                                      pressure_cutoff=cutoff))
        for name, scenario in noisy.items():
            table[name][f"hosm_inertia_pressure_{cutoff:g}_rms"] = rms(
                run_reference(model, scenario.inputs()).outputs["force"][:, 0]
                - scenario.truth["F"])
    return table


def q31_against_float64(config: Config, estimator: str, scenario: Scenario
                        ) -> dict[str, float]:
    """RMS of F_hat - F of the float64 reference and of the q31 integer model, one
    estimator of `config` on one scenario."""
    model = BUILDERS[estimator](config)
    fixed = fixed_programs(config, [build_program(model)])[0]
    reference = run_reference(model, scenario.inputs()).outputs["force"][:, 0]
    words = IntegerModel(fixed).run(quantize(scenario.inputs(),
                                             {s.name: s.fmt.frac_bits for s in fixed.inputs}))
    force_bits = next(s.fmt.frac_bits for s in fixed.outputs if s.name == "force")
    truth = scenario.truth["F"]
    return {"rms_float64": rms(reference - truth),
            "rms_q31": rms(words["force"].reshape(-1) * 2.0**-force_bits - truth)}


def variants_q31(config: Config) -> dict[str, Any]:
    """Per variant, estimator and scenario (press, trapezoid, saw): float64 and q31 RMS
    against the truth and whether q31 is within 1 % (+1 N) of float64."""
    runs = {"press": press_scenario(config), "trapezoid": trapezoid_scenario(config, 20.0),
            "saw": saw_scenario(config, 20.0)}
    table: dict[str, Any] = {}
    for variant, changes in VARIANTS.items():
        changed = varied(config, **changes)
        for estimator in BUILDERS:
            if estimator == "sta" and "hold" not in variant:
                continue  # the HOSM filter does not touch STA
            for name, scenario in runs.items():
                figures = q31_against_float64(changed, estimator, scenario)
                figures["within_1pc_1N"] = bool(
                    figures["rms_q31"] <= 1.01 * figures["rms_float64"] + 1.0)
                table[f"{variant}/{estimator}/{name}"] = figures
    return table


#: How long each run of the sensor check lasts, s: the creep's 2 s legs and its load's
#: 0.3 Hz swing meet again every 20 s, so that the scored runs (after the first second) cover
#: whole periods of both; over a shorter run the swing correlates with the direction, and
#: eq. (29)'s G-lag on it with any friction error (8 s of the press's creep: the paper's
#: friction beat the true friction there).
SENSOR_RUN_SECONDS = 21.0
#: The semantics the sensor check compares.
SENSOR_SEMANTICS = ("paper", "hold")
#: The machine the sensor check runs on by default: docs/new_machine.md's worked example, an
#: 80 kg press.
PRESS_EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "press"


def press_example() -> tuple[Config, DutyCycle]:
    """examples/press: its machine.toml and its duty cycle (duty_cycle.toml)."""
    config = load_config(PRESS_EXAMPLE / "machine.toml")
    return config, load_duty_cycle(PRESS_EXAMPLE / "duty_cycle.toml", config)


def sensor_runs(config: Config, duty_cycle: DutyCycle, estimator: str,
                workload: Workload = HEAVY_PRESS, duration: float = SENSOR_RUN_SECONDS
                ) -> dict[str, Scenario]:
    """What `config`'s sensors record of the machine's work, each run `duration` long: the
    duty cycle (its first `duration`), the long holds and the creep at twice the band of
    `estimator` ("sta" or "hosm"), the last two with the workload's loads."""
    band = standstill_band(varied(config, "hold"), estimator)
    samples = round(duration * config.fs)  # as many as the scenarios' runs
    cut = replace(duty_cycle, duration=(samples - 0.5) * config.Ts)
    return {"duty_cycle": simulate_duty_cycle(config, cut),
            "long_holds": long_holds_scenario(config, duration, workload=workload),
            "creep_2x_band": creep_scenario(config, 2.0 * band, duration, workload=workload)}


def sensor_scores(config: Config, duty_cycle: DutyCycle, grades: tuple[int, ...] = GRADES,
                  workload: Workload = HEAVY_PRESS, duration: float = SENSOR_RUN_SECONDS
                  ) -> dict[tuple[int, str, str, str], ForceScore]:
    """(bits, estimator, semantics, run) -> the force score of the float64 reference, for
    each stroke-sensor grade (bits over ranges.x, matching noise), estimator ("sta",
    "hosm", "hosm_inertia"), semantics (the paper's, "hold" with the band and travel
    derived from the grade's sensors) and run of `sensor_runs`. One batch of the reference
    per estimator and semantics: a column per grade and run."""
    graded = {bits: with_grade(config, bits) for bits in grades}
    runs = {(bits, kind): sensor_runs(c, duty_cycle, kind, workload, duration)
            for bits, c in graded.items() for kind in BUILDERS}
    scores: dict[tuple[int, str, str, str], ForceScore] = {}
    for label in _estimators(config):
        kind = "sta" if label == "sta" else "hosm"
        columns = [(bits, name, scenario) for bits in grades
                   for name, scenario in runs[bits, kind].items()]
        inputs = {key: np.stack([s.inputs()[key] for _, _, s in columns], axis=1)
                  for key in ("x", "p_r", "p_l")}
        for semantics in SENSOR_SEMANTICS:
            models = {}
            for bits in grades:
                builder, base = _estimators(graded[bits])[label]
                models[bits] = builder(varied(base, semantics))
            force = run_variants([models[bits] for bits, _, _ in columns],
                                 inputs).outputs["force"]
            for b, (bits, name, scenario) in enumerate(columns):
                scores[bits, label, semantics, name] = force_score(force[:, b], scenario)
    return scores


def standstill_sensors(config: Config, duty_cycle: DutyCycle, grades: tuple[int, ...] = GRADES,
                       workload: Workload = HEAVY_PRESS, duration: float = SENSOR_RUN_SECONDS
                       ) -> dict[str, Any]:
    """The figures of `sensor_scores` (RMS, its share of the peak load, holding and moving
    RMS, N), and each grade's sensor and what "hold" derives from it (bands, rest travel
    and window)."""
    table: dict[str, Any] = {}
    for bits in grades:
        hold = varied(with_grade(config, bits), "hold")
        detector = rest_detector(hold)
        table[f"{bits}bit/derived"] = {
            "x_resolution_m": hold.sensors.x_resolution, "x_noise_m": hold.sensors.x_noise,
            "band_sta_m_per_s": standstill_band(hold, "sta"),
            "band_hosm_m_per_s": standstill_band(hold, "hosm"),
            "travel_m": detector.travel, "window_samples": detector.window}
    for (bits, label, semantics, name), score in sensor_scores(
            config, duty_cycle, grades, workload, duration).items():
        table[f"{bits}bit/{label}/{semantics}/{name}"] = {
            "rms": score.rms, "rms_percent_of_peak": score.percent_of_peak,
            "holding_rms": score.holding, "moving_rms": score.moving}
    return table
