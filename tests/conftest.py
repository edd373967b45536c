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
from firmware_sim.runners.harness import CompiledEstimator, build
from firmware_sim.world.scenarios import PAPER_SCENARIOS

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
