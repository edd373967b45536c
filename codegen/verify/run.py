"""`verify` as a function: the generated estimators of a directory against their references,
on the host or on an emulated Cortex-M."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from codegen.config import Config
from codegen.generate import fixed_programs
from codegen.model.estimators import build_models
from codegen.program import build_program
from codegen.records.scenario import Scenario
from codegen.verify.compare import Row
from codegen.verify.core import CoreRunner
from codegen.verify.directory import find_estimators, support_sources, target_directory
from codegen.verify.host import HostRunner
from codegen.verify.references import FloatReference, Q31Reference

TARGETS = ("float64", "float32", "q31")
CORES = ("host", "m0", "m3", "m4")


@dataclass(frozen=True)
class Verification:
    """Every row of every estimator found, and where it ran."""

    target: str
    core: str
    directory: Path
    recording: str
    samples: int
    rows: list[Row]

    @property
    def passed(self) -> bool:
        return all(row.passed for row in self.rows)


def verify(config: Config, generated: Path, target: str, data: Scenario,
           core: str = "host") -> Verification:
    """Check what `generated` holds for `target` (see codegen/verify/references.py)."""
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
    rows: list[Row] = []
    for entry, reference in zip(found, references, strict=True):
        host = HostRunner(entry, support)
        runner = host if core == "host" else CoreRunner(entry, support, core, host.lib)
        rows += reference.check(runner, data)
    return Verification(target, core, directory, data.name, len(data.t), rows)
