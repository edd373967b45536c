"""`verify` as a function: the generated estimators of a directory against their references,
on the host or on an emulated Cortex-M, and, on the machine's own data with the true load,
their closed-loop estimates against the user's requirement ([accuracy])."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from codegen.config import AccuracyConfig, Config
from codegen.design.score import ForceScore, force_score, unmet
from codegen.model.estimators import build_models
from codegen.pipeline import fixed_programs
from codegen.program import build_program
from codegen.records.counts import in_step_units
from codegen.records.scenario import Scenario
from codegen.verify.compare import Row
from codegen.verify.core import CoreRunner
from codegen.verify.directory import find_estimators, support_sources, target_directory
from codegen.verify.host import HostRunner
from codegen.verify.references import FloatReference, Q31Reference

TARGETS = ("float64", "float32", "q31")
CORES = ("host", "m0", "m3", "m4")


@dataclass(frozen=True)
class Accuracy:
    """One estimator's closed-loop estimate against the true load: its figures and, when the
    run checks [accuracy], the requirements it misses (None when not checked)."""

    estimator: str
    score: ForceScore
    misses: list[str] | None

    @property
    def checked(self) -> bool:
        return self.misses is not None

    @property
    def passed(self) -> bool:
        return not self.misses


@dataclass(frozen=True)
class Verification:
    """Every row of every estimator found, and where it ran; the figures of each estimate
    against the true load (none without it), the requirement, and why it is not checked
    (None when it is)."""

    target: str
    core: str
    directory: Path
    recording: str
    samples: int
    rows: list[Row]
    accuracy: list[Accuracy]
    requirement: AccuracyConfig
    unchecked: str | None

    @property
    def equivalent(self) -> bool:
        return all(row.passed for row in self.rows)

    @property
    def accurate(self) -> bool:
        return all(a.passed for a in self.accuracy)

    @property
    def passed(self) -> bool:
        return self.equivalent and self.accurate


def unchecked_reason(config: Config, data: Scenario, machine_data: bool) -> str | None:
    """Why [accuracy] is not checked on `data`, or None when it is."""
    if not config.accuracy.required:
        return "the configuration has no [accuracy]: figures only"
    if data.truth is None:
        return (f"{data.name} has no true load (columns F, v, a, f): [accuracy] is not "
                "checked")
    if not machine_data:
        return ("[accuracy] is checked on --recording with the true load or on --duty-cycle, "
                "not on a built-in scenario: figures only")
    return None


def verify(config: Config, generated: Path, target: str, data: Scenario,
           core: str = "host", machine_data: bool = False) -> Verification:
    """Check what `generated` holds for `target` (see codegen/verify/references.py); with
    `machine_data` (the data are the machine's own: a recording or a duty cycle's response)
    and the true load, also each estimate against the configuration's [accuracy]."""
    directory = target_directory(generated, target)
    models = build_models(config, "all")
    found = find_estimators(directory, target, config, models)
    support = support_sources(directory, [f.model.name for f in found])
    if target == "q31":
        chosen = [f.model for f in found]
        lowered = fixed_programs(config, [build_program(m) for m in chosen])
        references = [Q31Reference(m.name, p) for m, p in zip(chosen, lowered, strict=True)]
    else:
        references = [FloatReference(f.model.name, target, f.model) for f in found]
    unchecked = unchecked_reason(config, data, machine_data)
    rows: list[Row] = []
    accuracy: list[Accuracy] = []
    for entry, reference in zip(found, references, strict=True):
        host = HostRunner(entry, support)
        runner = host if core == "host" else CoreRunner(entry, support, core, host.lib)
        checked = reference.check(runner, in_step_units(config, data))
        rows += checked.rows
        if checked.force is not None:
            score = force_score(checked.force, data)
            misses = None if unchecked is not None else unmet(config.accuracy, score)
            accuracy.append(Accuracy(entry.model.name, score, misses))
    return Verification(target, core, directory, data.name, len(data.t), rows, accuracy,
                        config.accuracy, unchecked)
