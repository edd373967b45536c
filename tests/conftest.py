"""Shared fixtures: the default configuration, the paper scenarios (20 s each), the models,
their float64 reference runs and the compiled generated targets. All built once per session."""

from __future__ import annotations

import importlib
import os
import signal
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings
from matplotlib.image import imread

from codegen.config import Config, load_config
from codegen.fixed.lowering_cache import CACHE_VARIABLE
from codegen.model.estimators import BUILDERS
from codegen.records.scenario import Scenario
from codegen.reference import ReferenceResult, run_reference
from firmware_sim.runners.harness import CompiledEstimator, build
from firmware_sim.world.scenarios import PAPER_SCENARIOS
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
    return BUILDERS[estimator](default_config())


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
def _ctrl_c_as_in_a_terminal():
    """Ctrl-C raises KeyboardInterrupt, in this process and in the commands it starts, as
    at a terminal: a suite started in the background of a shell without job control inherits
    SIGINT ignored, and then the tests of what an interrupt does would test nothing."""
    previous = signal.getsignal(signal.SIGINT)
    if previous == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    if previous == signal.SIG_IGN:
        signal.signal(signal.SIGINT, previous)


@pytest.fixture(scope="session", autouse=True)
def _temporary_files_in_the_run_s_directory(tmp_path_factory):
    """What this process makes with tempfile (the directories a test file keeps for the
    process, the files of the commands run in process) lies under the run's base temporary
    directory, which pytest removes as it removes the run's other directories (it keeps
    the last three runs'; a --basetemp is emptied by the next run), not left in /tmp."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(tempfile, "tempdir", str(tmp_path_factory.mktemp("tempfile")))
        yield


@pytest.fixture(scope="session", autouse=True)
def _each_lowering_once_per_run(tmp_path_factory):
    """The q31 lowering of a program takes seconds (the range and error analysis), and
    generate, verify, the integer-model checks, the envelope checks and the commands the
    tests start ask for the same ones again and again: $SMO_LOWERING_CACHE
    (codegen/fixed/lowering_cache.py) in this run's own directory shares each one between
    the workers and their commands, and nothing outlives the run."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(CACHE_VARIABLE, str(run_directory(tmp_path_factory, "lowerings")))
        yield


#: Where the float64 reference is run on data that other tests run it on too: the tests'
#: own expectations, verify's, the ST test bench's vectors and simulate's.
#: (Imported here if a command has not loaded them yet; bench, which times the reference, and
#: the design searches are left alone.)
REFERENCE_USERS = ("codegen.verify.references", "codegen.verify.testbench",
                   "codegen.targets.st.backend", "codegen.cli.simulate")


@pytest.fixture(scope="session", autouse=True)
def _each_reference_run_once_per_run(tmp_path_factory):
    """The float64 reference is a pure function of the model and the inputs, 40000 Python
    steps on a paper scenario: each run is computed once per run and shared by the workers
    (tests/shared_results.py), wherever the tests, verify, the ST test bench or simulate
    ask for it in this process. The tests of the reference itself get its results as
    before."""
    import codegen.reference.float64

    for name in REFERENCE_USERS:
        importlib.import_module(name)
    original = codegen.reference.float64.run_reference
    stored = shared(original, run_directory(tmp_path_factory, "references"))

    def once(model, inputs, record_states=False, **options):
        """A run without its states is the run with them, less the states (the same
        outputs: tests/project/test_suite_infrastructure.py), so both kinds of request share it;
        with non-finite inputs, which a recording of states refuses, it is a run of its
        own."""
        if record_states or options:
            return stored(model, inputs, record_states, **options)
        try:
            return replace(stored(model, inputs, True), states=None)
        except ValueError:
            return stored(model, inputs, False)

    with pytest.MonkeyPatch.context() as patch:
        for module in binding_modules(original, ("tests.", *REFERENCE_USERS)):
            patch.setattr(module, original.__name__, once)
        yield


@pytest.fixture(scope="session", autouse=True)
def _each_scenario_simulated_once_per_run(tmp_path_factory):
    """A simulated scenario is a function of its arguments (the noise is seeded): the paper
    scenarios, which verify, simulate, the fixtures and many tests make again and again,
    each take seconds of true friction at ten times the rate, so each is simulated once per
    run and shared by the workers. A motion or load that cannot be pickled (a lambda) is
    simulated each time, as before."""
    import firmware_sim.world.scenarios

    original = firmware_sim.world.scenarios.simulate
    once = shared(original, run_directory(tmp_path_factory, "scenarios"))
    with pytest.MonkeyPatch.context() as patch:
        for module in binding_modules(original, ("firmware_sim.", "tests.")):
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
    image = imread(path)  # floats in [0, 1], a row of channels per pixel
    levels = np.round(image.reshape(-1, image.shape[-1]) * 255).astype(np.int64)
    colours = levels @ (256 ** np.arange(levels.shape[1], dtype=np.int64))  # one number each
    assert image.std() > 0.01 and len(np.unique(colours)) > 3


# --- spreading the suite over the pytest-xdist workers ----------------------------------------
# `--dist loadgroup` (pyproject.toml) sends each group to one worker. A test's group is its
# file, so that a file's tests share what the file caches per process, unless the test is
# marked `spread`: then each of its cases is a group of its own, or, with parameter names,
# one with every case of the file that has the same values of them. Groups holding `slow`
# tests go first, the longest first, so that no worker is left with one at the end.


def _group(item: pytest.Item) -> str:
    module = item.nodeid.split("::")[0]
    spread = item.get_closest_marker("spread")
    if spread is None:
        return module
    params = getattr(getattr(item, "callspec", None), "params", {})
    if spread.args and all(name in params for name in spread.args):
        values = "-".join(f"{params[name]}" for name in spread.args)
        return f"{module}::{values}"
    return item.nodeid if not spread.args else f"{module}::{item.originalname}"


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Each test in its group (xdist_group: where none is given), the groups in the order
    of the worker's queue: most `slow` tests first, then most tests, then as collected. The
    order is a function of the collection alone, the same in every worker."""
    groups: dict[str, list[pytest.Item]] = {}
    for item in items:
        if item.get_closest_marker("xdist_group") is None:
            # a group name is what follows the last "@" of a node id: no "@", "[" or "]"
            name = _group(item).translate(str.maketrans("@[]", "___"))
            item.add_marker(pytest.mark.xdist_group(name))
        marker = item.get_closest_marker("xdist_group")
        groups.setdefault(str(marker.args[0] if marker.args else marker.kwargs.get("name")),
                          []).append(item)
    ranked = sorted(groups.values(), key=lambda group: (
        -sum(1 for item in group if item.get_closest_marker("slow")), -len(group)))
    items[:] = [item for group in ranked for item in group]
