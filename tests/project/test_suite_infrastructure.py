"""The suite's own machinery: conftest.py installs nothing; results shared between workers
(tests/shared_results.py) are computed once, handed out as copies and never kept for a call
that raised; every test is in one xdist group, a file's tests together unless marked
`spread`, and the groups queued with the slow ones first; a command run in the test's own
process says what it says in a fresh interpreter, and writes the warnings it raises to
stderr once per place, as PYTHONWARNINGS=default does."""

from __future__ import annotations

import ast
import pickle
import tempfile
import warnings
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from tests.cli.helpers import in_process, smo_codegen
from tests.conftest import ROOT
from tests.shared_results import shared


def test_conftest_installs_nothing():
    """conftest.py starts no process: what the suite needs, .ci/run installs."""
    tree = ast.parse((ROOT / "tests" / "conftest.py").read_text())
    modules = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
               for alias in node.names}
    modules |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert not modules & {"subprocess", "shutil", "pip"}, modules
    calls = {node.func.attr for node in ast.walk(tree) if isinstance(node, ast.Call)
             and isinstance(node.func, ast.Attribute)}
    assert not calls & {"system", "popen", "run", "Popen", "check_call", "check_output"}


def test_temporary_directories_are_the_run_s(tmp_path_factory):
    """A directory a test file makes with tempfile is removed with the run's own."""
    made = Path(tempfile.mkdtemp(prefix="smo-"))
    assert made.is_relative_to(tmp_path_factory.getbasetemp()), made


def test_a_shared_result_is_computed_once_and_handed_out_as_copies(tmp_path):
    calls = []

    def costly(values: list[int], scale: int = 1) -> dict[str, list[int]]:
        calls.append((tuple(values), scale))
        return {"scaled": [v * scale for v in values]}

    one, other = shared(costly, tmp_path), shared(costly, tmp_path)  # two workers
    first = one([1, 2], scale=3)
    first["scaled"].append(99)  # what a test does to its result stays its own
    assert other([1, 2], scale=3) == {"scaled": [3, 6]}
    assert one([1, 2], scale=3) == {"scaled": [3, 6]}
    assert calls == [((1, 2), 3)]
    assert other([1, 2], scale=4) == {"scaled": [4, 8]} and len(calls) == 2
    assert not list(tmp_path.glob(".*.tmp"))


def test_a_call_that_raises_or_cannot_be_pickled_is_computed_each_time(tmp_path):
    calls = []

    def failing(value: object) -> object:
        calls.append(value)
        if value == "bad":
            raise ValueError("refused")
        return [value]

    once = shared(failing, tmp_path)
    for _ in range(2):
        with pytest.raises(ValueError, match="refused"):
            once("bad")
    unpicklable = lambda: None  # noqa: E731
    with pytest.raises((pickle.PicklingError, AttributeError)):
        pickle.dumps(unpicklable)
    assert once(unpicklable) == [unpicklable] and once(unpicklable) == [unpicklable]
    assert calls == ["bad", "bad", unpicklable, unpicklable]
    assert not list(tmp_path.iterdir())


def _group(item: pytest.Item) -> str:
    marker = item.get_closest_marker("xdist_group")
    assert marker is not None and len(marker.args) == 1, item.nodeid
    return marker.args[0]


def test_every_test_is_in_one_group_queued_together(request):
    items = request.session.items
    groups = [_group(item) for item in items]
    runs = [g for k, g in enumerate(groups) if k == 0 or groups[k - 1] != g]
    assert len(runs) == len(set(runs)), "a group's tests are not together in the queue"
    assert all(not set(g) & set("@[]") for g in groups)
    slow = Counter(g for g, item in zip(groups, items, strict=True)
                   if item.get_closest_marker("slow"))
    counts = [slow[g] for g in runs]
    assert counts == sorted(counts, reverse=True), "a group with more slow tests waits"


def test_a_file_is_one_group_unless_spread(request):
    by_file: dict[str, set[str]] = {}
    for item in request.session.items:
        if item.get_closest_marker("spread") is None:
            by_file.setdefault(item.nodeid.split("::")[0], set()).add(_group(item))
    assert all(groups == {name} for name, groups in by_file.items()), by_file


def test_spread_cases_go_alone_or_with_their_parameter_values(request):
    items = {item.nodeid: item for item in request.session.items}
    envelope = [i for n, i in items.items() if n.startswith("tests/fixed/test_envelope.py::")]
    isqrt = [i for n, i in items.items()
             if n.startswith("tests/fixed/test_isqrt_exhaustive.py::test_isqrt_top_is_exact")]
    if not envelope or not isqrt:
        pytest.skip("run with the whole suite (or these files): it reads their collection")
    cases = Counter(_group(i) for i in envelope)
    assert len(cases) == 8 and set(cases.values()) == {3}  # three tests for each case
    for item in envelope:
        params = item.callspec.params
        assert _group(item).endswith(f"{params['plant']}-{params['variant']}")
    assert len({_group(i) for i in isqrt}) == len(isqrt) == 8


def test_a_reference_run_has_the_same_outputs_with_and_without_its_states():
    """What lets the suite serve a run without states from the stored run with them."""
    from codegen.reference.float64 import run_reference  # the function, not the suite's
    from tests.conftest import model, paper_scenario

    inputs = {k: v[:4000] for k, v in paper_scenario("saw").inputs().items()}
    for estimator in ("sta", "hosm"):
        with_states = run_reference(model(estimator), inputs, record_states=True)
        without = run_reference(model(estimator), inputs)
        assert without.states is None and with_states.states
        for field, values in with_states.outputs.items():
            np.testing.assert_array_equal(without.outputs[field], values, err_msg=field)
        np.testing.assert_array_equal(without.status, with_states.status)


@pytest.mark.parametrize("argv", [
    ["generate", "--target", "q31", "--config", "c.toml", "--out", "out"],  # a refusal
    ["generate", "--target", "q32"],  # argparse's usage error
    ["generate", "--help"],
], ids=["refusal", "usage", "help"])
def test_a_command_in_process_says_what_it_says_in_a_fresh_interpreter(tmp_path, argv):
    (tmp_path / "c.toml").write_text("[friction]\ntau = 0.00026\n")
    fresh, here = smo_codegen(argv, tmp_path), in_process(argv, tmp_path)
    assert (here.returncode, here.stdout, here.stderr) == (
        fresh.returncode, fresh.stdout, fresh.stderr)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]


def test_a_warning_in_process_is_written_to_stderr_once_per_place(tmp_path):
    def warns(argv: list[str]) -> int:
        for _ in range(3):
            warnings.warn("the filter is close to unstable", RuntimeWarning, stacklevel=1)
        return 0

    for _ in range(2):  # each command afresh, as each fresh interpreter
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # what the caller's filters say does not matter
            result = in_process([], tmp_path, warns)
        assert result.returncode == 0
        assert result.stderr.count("RuntimeWarning: the filter is close to unstable") == 1, (
            result.stderr)
