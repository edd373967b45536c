"""The design search of `smo-codegen tune`: every design choice the configuration has, scored
on data with the true load (a duty cycle run on the configured machine, or a recording with
truth), and the best complete design.

A design is a set of tuned keys applied to the configuration as the user wrote it, so the
configuration that is scored is the one that is written. The choices:

- STA: L (k1, k2 by eq. 10);
- HOSM: L, hosm.filter and its pressure low-pass (order 2 at each of PRESSURE_CUTOFFS);
- shared by both: the low-pass G (the configured one, or a Butterworth of tune.filter_order
  at CUTOFF_RATIOS times w_c) and friction.standstill ("paper", or "hold" with its travel
  at TRAVEL_FACTORS times the configured or derived one; the band stays as configured or
  derived from the sensors).

The search goes by coordinates, each round one batch per model structure (codegen.reference
.run_variants: a batch's columns cost little more than one, its rows the whole time), the
batches spread over the cores: L and G at the configured semantics; then the standstill rule
and HOSM's filter placement at the best G, each with L again, finer, around the best. The
winner is then scored exactly as it will be written (unless a column already was), and
kept only where no estimator scores worse than with the configuration read; the choices
shared by both estimators go to the lower sum of their objectives.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from codegen.config import Config, config_from_dict
from codegen.config.actuator import chattering
from codegen.config.gains import sta_gains
from codegen.design.envelope import envelope_L
from codegen.design.placement import PRESSURE_CUTOFFS, PRESSURE_ORDER
from codegen.design.score import ForceScore, force_scores, objective
from codegen.errors import UserError
from codegen.model.blocks import LinearFilter, StepModel
from codegen.model.butterworth import butterworth
from codegen.model.estimators import hosm_estimator, rest_detector, sta_estimator
from codegen.records.scenario import Scenario
from codegen.reference import run_variants

#: The L values of the first round: log-spaced over this many decades around the envelope's
#: L (codegen.design.envelope), with the configured L added.
L_DECADES = 1.5
L_POINTS = 9
#: The finer round around the best L: this many points between its grid neighbours.
L_REFINE_POINTS = 5
#: The Butterworth cut-offs tried, in units of the chattering frequency w_c (eq. 18).
CUTOFF_RATIOS = (0.5, 0.8, 1.32, 2.0, 3.0)
#: The rest detector's travel tried with standstill = "hold", times the configured or derived.
TRAVEL_FACTORS = (0.5, 1.0, 2.0, 4.0)
#: The shortest data a design is scored on, s (the first second is the start-up's).
MIN_SECONDS = 3.0
ESTIMATORS = ("sta", "hosm")
BUILDERS = {"sta": sta_estimator, "hosm": hosm_estimator}

#: A design: tuned keys (section, key) -> value; None removes the key (derived again).
Keys = dict[tuple[str, str], Any]


def applied(raw: dict[str, Any], keys: Keys) -> dict[str, Any]:
    """The configuration as written, with the tuned keys set (or removed, for None)."""
    out = copy.deepcopy(raw)
    for (section, key), value in keys.items():
        table = out.setdefault(section, {})
        if not isinstance(table, dict):
            raise UserError(f"[{section}] is {table!r}, not a table of keys")
        if value is None:
            table.pop(key, None)
        else:
            table[key] = list(value) if isinstance(value, tuple) else value
    return out


def sta_keys(L: float) -> Keys:
    k1, k2 = sta_gains(L)
    return {("sta", "L"): L, ("sta", "k1"): k1, ("sta", "k2"): k2}


def hosm_placement_keys(name: str) -> Keys:
    """hosm.filter and its pressure low-pass for a placement name of `placements()`."""
    if name == "estimate":
        return {("hosm", "filter"): "estimate", ("hosm", "pressure_filter_order"): None,
                ("hosm", "pressure_cutoff"): None}
    if name == "inertia":
        return {("hosm", "filter"): "inertia", ("hosm", "pressure_filter_order"): None,
                ("hosm", "pressure_cutoff"): None}
    cutoff = float(name.removeprefix("inertia+pressure_"))
    return {("hosm", "filter"): "inertia", ("hosm", "pressure_filter_order"): PRESSURE_ORDER,
            ("hosm", "pressure_cutoff"): cutoff}


def placements(config: Config) -> list[str]:
    below_nyquist = [c for c in PRESSURE_CUTOFFS if c < math.pi * config.fs]
    return ["estimate", "inertia", *(f"inertia+pressure_{c:g}" for c in below_nyquist)]


def placement_of(config: Config) -> str | None:
    """The placement name of a configuration, None when it is not one of `placements()`."""
    hosm = config.hosm
    if hosm.filter == "estimate":
        return "estimate"
    if hosm.pressure_filter_order == 0:
        return "inertia"
    if hosm.pressure_filter_order == PRESSURE_ORDER and hosm.pressure_cutoff in PRESSURE_CUTOFFS:
        return f"inertia+pressure_{hosm.pressure_cutoff:g}"
    return None


def lowpass_keys(config: Config) -> dict[str, Keys]:
    """The low-pass candidates: as configured, and the Butterworths at CUTOFF_RATIOS w_c."""
    omega_c = chattering(config.actuator).omega_c
    out: dict[str, Keys] = {"configured": {}}
    for ratio in CUTOFF_RATIOS:
        try:
            design = butterworth(config.tune.filter_order, ratio * omega_c, config.Ts,
                                 config.filter.discretisation)
        except UserError:  # above Nyquist, or a DC gain the discretisation loses
            continue
        out[f"butterworth_{ratio:g}wc"] = {("filter", "numerator"): design.numerator,
                                           ("filter", "denominator"): design.denominator}
    return out


def standstill_keys(config: Config) -> dict[str, Keys]:
    """The standstill candidates: the paper's, and "hold" at each travel factor."""
    base = config.standstill.travel
    hold = replace(config, standstill=replace(config.standstill, mode="hold"))
    derived = rest_detector(hold).travel if base is None else base
    out: dict[str, Keys] = {"paper": {("friction", "standstill"): "paper",
                                      ("friction", "standstill_travel"): None}}
    for factor in TRAVEL_FACTORS:
        travel = None if factor == 1.0 and base is None else factor * derived
        out[f"hold_travel_x{factor:g}"] = {("friction", "standstill"): "hold",
                                           ("friction", "standstill_travel"): travel}
    return out


@dataclass(frozen=True)
class Candidate:
    """One design to score: its label, tuned keys and resolved configuration."""

    label: str
    keys: Keys
    config: Config


#: The name of HOSM's pressure low-pass in the model (codegen.model.estimators).
PRESSURE_FILTER = "u_bar"


def _model(estimator: str, config: Config) -> StepModel:
    """The estimator's model; "inertia" without a pressure low-pass as the one with it, its
    coefficients those of the identity (y = w exactly), so that every placement of "inertia"
    runs in one batch."""
    hosm = config.hosm
    if estimator == "sta" or hosm.filter != "inertia" or hosm.pressure_filter_order:
        return BUILDERS[estimator](config)
    with_filter = replace(config, hosm=replace(hosm, pressure_filter_order=PRESSURE_ORDER,
                                               pressure_cutoff=PRESSURE_CUTOFFS[0]))
    model = hosm_estimator(with_filter)
    identity = (1.0,) + (0.0,) * PRESSURE_ORDER
    steps = [replace(s, b=identity, a=identity) if isinstance(s, LinearFilter)
             and s.name == PRESSURE_FILTER else s for s in model.steps]
    return replace(model, steps=steps)


def _score_batch(estimator: str, configs: list[Config], data: Scenario
                 ) -> list[ForceScore]:
    """One batch: the estimator of each configuration (all of one structure) on the data."""
    result = run_variants([_model(estimator, c) for c in configs], data.inputs())
    return force_scores(result.outputs["force"], data)


def _structure_key(estimator: str, config: Config) -> tuple:
    key: tuple = (estimator, config.standstill.mode)
    return (*key, config.hosm.filter) if estimator == "hosm" else key


def _same_model(estimator: str, one: Config, other: Config) -> bool:
    """Whether the two configurations give the estimator the same model: same structure,
    parameter values and filter coefficients."""
    a, b = _model(estimator, one), _model(estimator, other)
    filters = [(s.b, s.a) for s in a.steps if isinstance(s, LinearFilter)]
    return (_structure_key(estimator, one) == _structure_key(estimator, other)
            and a.parameters == b.parameters
            and filters == [(s.b, s.a) for s in b.steps if isinstance(s, LinearFilter)])


class Scorer:
    """Scores candidates per estimator, batching those of one structure and spreading the
    batches over the cores; `progress(n)` is told of every n scored candidates."""

    def __init__(self, data: Scenario, progress: Callable[[int], None] | None = None,
                 workers: int | None = None) -> None:
        self.data = data
        self.progress = progress
        self.workers = workers or min(2, os.cpu_count() or 1)

    def score(self, jobs: list[tuple[str, Candidate]]) -> list[ForceScore]:
        """The score of each (estimator, candidate), in order."""
        groups: dict[tuple, list[int]] = {}
        for i, (estimator, cand) in enumerate(jobs):
            groups.setdefault(_structure_key(estimator, cand.config), []).append(i)
        tasks = [(key[0], [jobs[i][1].config for i in members], members)
                 for key, members in groups.items()]
        tasks.sort(key=lambda task: -len(task[1]))  # the largest batches first
        scores: list[ForceScore | None] = [None] * len(jobs)
        if self.workers > 1 and len(tasks) > 1:
            with ProcessPoolExecutor(max_workers=self.workers) as pool:
                futures = [(pool.submit(_score_batch, est, cfgs, self.data), members)
                           for est, cfgs, members in tasks]
                for future, members in futures:
                    self._store(scores, members, future.result())
        else:
            for est, cfgs, members in tasks:
                self._store(scores, members, _score_batch(est, cfgs, self.data))
        return [s for s in scores if s is not None]

    def _store(self, scores: list, members: list[int], found: list[ForceScore]) -> None:
        for i, s in zip(members, found, strict=True):
            scores[i] = s
        if self.progress:
            self.progress(len(members))


@dataclass(frozen=True)
class Outcome:
    """What the search found: the tuned keys, the scores before and after per estimator,
    and why a choice was kept as configured, if one was."""

    keys: Keys
    before: dict[str, ForceScore]
    after: dict[str, ForceScore]
    choices: dict[str, str]
    notes: list[str]


def expected_candidates(config: Config, estimators: list[str]) -> int:
    """How many scorings the search makes (for the progress bar's total)."""
    lowpasses = len(lowpass_keys(config))
    rules = len(TRAVEL_FACTORS) + 1
    per = {"sta": (L_POINTS + 1) * lowpasses + rules * L_REFINE_POINTS,
           "hosm": (L_POINTS + 1) * lowpasses + rules * len(placements(config))
           * L_REFINE_POINTS}
    return sum(per[e] for e in estimators) + 2 * len(ESTIMATORS)


def _L_of(config: Config, estimator: str) -> float:
    return config.sta.L if estimator == "sta" else config.hosm.L


def _grid(config: Config, estimator: str) -> np.ndarray:
    """L_POINTS values over L_DECADES decades centred on the envelope's L, and the
    configured L."""
    centre = math.log10(envelope_L(config, estimator))
    grid = np.logspace(centre - L_DECADES / 2, centre + L_DECADES / 2, L_POINTS)
    return np.unique(np.append(grid, _L_of(config, estimator)))


def _rule_text(keys: Keys) -> str:
    """A standstill candidate as the keys it writes."""
    mode, travel = keys[("friction", "standstill")], keys[("friction", "standstill_travel")]
    if mode == "paper":
        return "paper"
    return f"hold, standstill_travel {'derived' if travel is None else f'{travel:.3g} m'}"


def _estimator_L_keys(estimator: str, L: float) -> Keys:
    return sta_keys(L) if estimator == "sta" else {("hosm", "L"): L}


def search(raw: dict[str, Any], config: Config, data: Scenario, estimators: list[str],
           progress: Callable[[int], None] | None = None) -> Outcome:
    """The best complete design for `estimators` on the data (truth F and v needed)."""
    if data.truth is None or "F" not in data.truth:
        raise UserError(f"{data.name}: the design search scores against the true load; give a "
                        "duty cycle or a recording with the columns F, v, a, f")
    seconds = float(data.t[-1] - data.t[0])
    if seconds < MIN_SECONDS:
        raise UserError(f"{data.name}: {seconds:g} s of data; the design search needs at least "
                        f"{MIN_SECONDS:g} s (the first second is the start-up's)")
    scorer = Scorer(data, progress)
    accuracy = config.accuracy

    def make(label: str, keys: Keys) -> Candidate | None:
        try:
            return Candidate(label, keys, config_from_dict(applied(raw, keys), config.source))
        except UserError:  # a combination the configuration's rules refuse
            return None

    scored: list[ForceScore] = []

    def run(jobs: list[tuple[str, Candidate]]) -> list[float]:
        scored[:] = scorer.score(jobs)
        return [objective(s, accuracy) for s in scored]

    read = Candidate("read", {}, config)
    chosen: Keys = {}
    choices: dict[str, str] = {}
    # Round 1: L and the low-pass G at the configured semantics, with the configuration read.
    lowpasses = lowpass_keys(config)
    jobs = [(e, read) for e in ESTIMATORS]
    for estimator in estimators:
        jobs += [(estimator, c) for name, lp in lowpasses.items()
                 for L in _grid(config, estimator)
                 if (c := make(name, {**lp, **_estimator_L_keys(estimator, float(L))}))]
    values = run(jobs)
    before_jobs = len(ESTIMATORS)
    before = dict(zip(ESTIMATORS, scored[:before_jobs], strict=True))
    best: dict[tuple[str, str], tuple[float, Candidate]] = {}
    for (estimator, cand), value in zip(jobs[before_jobs:], values[before_jobs:], strict=True):
        if value < best.get((estimator, cand.label), (math.inf, cand))[0]:
            best[(estimator, cand.label)] = (value, cand)
    shared = min(lowpasses, key=lambda n: sum(best.get((e, n), (math.inf,))[0]
                                              for e in estimators))
    chosen.update(lowpasses[shared])
    choices["filter"] = shared
    for estimator in estimators:
        chosen.update(_estimator_L_keys(estimator, _L_of(best[(estimator, shared)][1].config,
                                                          estimator)))
    # Round 2: the standstill rule (shared) and HOSM's filter placement at that G, each with
    # L again, finer, between the first round's neighbours of the best L.
    rules = standstill_keys(config)
    step = 10 ** (L_DECADES / (L_POINTS - 1))
    jobs = []
    for estimator in estimators:
        here = _L_of(best[(estimator, shared)][1].config, estimator)
        names = placements(config) if estimator == "hosm" else [""]
        jobs += [(estimator, c) for rule, keys in rules.items() for name in names
                 for L in np.geomspace(here / step, here * step, L_REFINE_POINTS)
                 if (c := make(f"{rule}|{name}",
                               {**chosen, **keys, **(hosm_placement_keys(name) if name else {}),
                                **_estimator_L_keys(estimator, float(L))}))]
    values = run(jobs)
    per_rule: dict[tuple[str, str], tuple[float, Candidate, ForceScore]] = {}
    for (estimator, cand), value, score in zip(jobs, values, scored, strict=True):
        rule = cand.label.split("|")[0]
        if value < per_rule.get((estimator, rule), (math.inf,))[0]:
            per_rule[(estimator, rule)] = (value, cand, score)
    rule = min(rules, key=lambda r: sum(per_rule.get((e, r), (math.inf,))[0]
                                        for e in estimators))
    chosen.update(rules[rule])
    choices["friction.standstill"] = _rule_text(rules[rule])
    winners: dict[str, tuple[Config, ForceScore]] = {}
    for estimator in estimators:
        _, winner, score = per_rule[(estimator, rule)]
        winners[estimator] = (winner.config, score)
        chosen.update(_estimator_L_keys(estimator, _L_of(winner.config, estimator)))
        if estimator == "hosm":
            placement = winner.label.split("|")[1]
            chosen.update(hosm_placement_keys(placement))
            choices["hosm.filter"] = placement
    # The winner scored exactly as it will be written (a column already run whose model is
    # the same is not run again); kept only if no estimator scores worse than before.
    tuned = make("tuned", chosen)
    notes: list[str] = []
    after = dict(before)
    if tuned is not None:
        known = {e: s for e, (c, s) in winners.items() if _same_model(e, c, tuned.config)}
        rest = [e for e in ESTIMATORS if e not in known]
        after = {**known, **dict(zip(rest, scorer.score([(e, tuned) for e in rest]),
                                     strict=True))}
        if progress:
            progress(len(known))  # counted in the total, not run again
    worse = [e for e in ESTIMATORS if tuned is None or
             objective(after[e], accuracy) > objective(before[e], accuracy)]
    if worse:
        notes.append(f"the best design found scores worse for {', '.join(worse)} than the "
                     "configuration read; the configuration read is kept")
        chosen, after, choices = {}, before, {}
    return Outcome(chosen, before, after, choices, notes)
