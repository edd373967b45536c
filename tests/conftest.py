"""Shared fixtures: the default configuration, the paper scenarios (20 s each), the models,
their float64 reference runs and the compiled generated targets. All built once per session."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings
from matplotlib.image import imread

from codegen.config import Config, load_config
from codegen.model.estimators import hosm_estimator, sta_estimator
from codegen.records.scenario import Scenario
from codegen.reference import ReferenceResult, run_reference
from firmware_sim.harness import CompiledEstimator, build
from firmware_sim.scenarios import PAPER_SCENARIOS
from tests.shared_results import binding_modules, run_directory, shared

# CI replays a fixed sequence of examples (a red CI is then reproducible); local runs explore
# new ones each time and record failures in .hypothesis/.
settings.register_profile("ci", derandomize=True, deadline=None)
if os.environ.get("CI"):
    settings.load_profile("ci")

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"
ESTIMATOR_NAMES = {"sta": "sta_observer", "hosm": "hosm_observer"}
OUTPUTS = ("force", "velocity", "acceleration", "friction")


@cache
def default_config() -> Config:
    return load_config()


@cache
def paper_scenario(name: str) -> Scenario:
    return PAPER_SCENARIOS[name](default_config(), duration=20.0)


@cache
def model(estimator: str):
    builder = {"sta": sta_estimator, "hosm": hosm_estimator}[estimator]
    return builder(default_config())


@cache
def reference(estimator: str, scenario: str) -> ReferenceResult:
    return run_reference(model(estimator), paper_scenario(scenario).inputs(),
                         record_states=True)


def compiled(target: str, estimator: str) -> CompiledEstimator:
    return build(GENERATED / target, ESTIMATOR_NAMES[estimator])


@pytest.fixture(scope="session")
def config() -> Config:
    return default_config()


@pytest.fixture(scope="session", autouse=True)
def _each_lowering_once_per_run(tmp_path_factory):
    """The q31 lowering of a program, a pure function of the program and its ranges, takes
    seconds (the range and error analysis), and generate, verify, the integer-model checks
    and the envelope checks ask for the same ones again and again, in every worker: each is
    computed once per run and shared (tests/shared_results.py). What goes through
    `fixed_programs` gets a copy of the one lowering; the command-line runs in a process of
    their own lower as usual."""
    import codegen.generate

    lowering = shared(codegen.generate.lower_program, run_directory(tmp_path_factory,
                                                                     "lowerings"))
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(codegen.generate, "lower_program", lowering)
        yield


#: Where the float64 reference is run on data that other tests run it on too: the tests'
#: own expectations, verify's, the ST test bench's vectors and simulate's.
REFERENCE_USERS = ("tests.", "codegen.verify.", "codegen.backends.st", "codegen.cli.simulate")


@pytest.fixture(scope="session", autouse=True)
def _each_reference_run_once_per_run(tmp_path_factory):
    """The float64 reference is a pure function of the model and the inputs, 40000 Python
    steps on a paper scenario: each run is computed once per run and shared by the workers
    (tests/shared_results.py), wherever the tests, verify, the ST test bench or simulate
    ask for it in this process. The tests of the reference itself get its results as
    before."""
    import codegen.reference.float64

    original = codegen.reference.float64.run_reference
    once = shared(original, run_directory(tmp_path_factory, "references"))
    with pytest.MonkeyPatch.context() as patch:
        for module in binding_modules(original, REFERENCE_USERS):
            patch.setattr(module, original.__name__, once)
        yield


def require_debian_tools(missing: Callable[[], str | None], packages: Sequence[str]) -> None:
    """Go on only when `missing()` says the tools are here; else skip saying how to install
    `packages`, or fail where SMO_REQUIRE_EMBEDDED is set (.ci/run installs them and sets
    it, so that its embedded tests never skip). The suite itself installs nothing."""
    problem = missing()
    if problem:
        if os.environ.get("SMO_REQUIRE_EMBEDDED"):
            pytest.fail(f"embedded toolchain missing: {problem}")
        pytest.skip(f"embedded toolchain missing: {problem} (as root: apt-get update && "
                    f"apt-get install -y {' '.join(packages)})")


def assert_nontrivial_png(path: Path) -> None:
    """A PNG that is there, of some size, and not one flat colour."""
    data = path.read_bytes()
    assert data.startswith(b"\x89PNG") and len(data) > 5000
    image = imread(path)
    assert image.std() > 0.01 and len(np.unique(image.reshape(-1, image.shape[-1]), axis=0)) > 3
