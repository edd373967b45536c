"""Every generated directory compiles with the strict warning set, and runs clean under
UBSan and ASan with results identical to the ordinary build."""

from __future__ import annotations

import re
import subprocess

import numpy as np
import pytest

from firmware_sim.native import run_native
from tests.conftest import ESTIMATOR_NAMES, GENERATED, compiled, paper_scenario

STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wshadow",
          "-Wdouble-promotion", "-Werror"]
SOURCES = sorted(GENERATED.glob("*/*.c"))


@pytest.mark.parametrize("source", SOURCES, ids=[f"{p.parent.name}/{p.name}" for p in SOURCES])
def test_strict_warnings(source, tmp_path):
    result = subprocess.run(["cc", *STRICT, "-c", str(source), "-o", str(tmp_path / "x.o")],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


def test_there_is_something_to_compile():
    assert {p.parent.name for p in SOURCES} == {"float64", "float32"}
    assert len(SOURCES) == 4


@pytest.mark.parametrize("target", ["float64", "float32"])
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_sanitized_build_runs_clean_and_agrees(target, estimator):
    scenario = paper_scenario("saw")
    inputs = {k: v[:8000] for k, v in scenario.inputs().items()}
    sanitized = run_native(GENERATED / target, ESTIMATOR_NAMES[estimator], inputs)
    plain = compiled(target, estimator).run(inputs)
    for field, values in plain.items():
        np.testing.assert_array_equal(sanitized[field], values, err_msg=field)


@pytest.mark.parametrize("source", SOURCES, ids=[f"{p.parent.name}/{p.name}" for p in SOURCES])
def test_code_is_what_one_would_write_by_hand(source):
    code = source.read_text()
    body = re.sub(r"/\*.*?\*/", "", code, flags=re.S)
    assert "pow" not in body, "a rational power was not lowered to sqrt/cbrt and multiplies"
    assert not re.search(r"[^/*]/[^/*]", body), "division in generated code"
    used = set(re.findall(r"\b(sqrtf?|expf?|logf?|fabsf?|cbrtf?|powf?)\(", body))
    declared = re.search(r"libm functions used: ([a-z, ]+)\.", code).group(1).split(", ")
    assert used == set(declared)
    if source.parent.name == "float32":
        assert "double" not in body
        assert all(name.endswith("f") for name in used)
        literals = re.findall(r"(?<![\w.])\d+\.\d*(?:e[+-]?\d+)?f?", body)
        assert literals and all(lit.endswith("f") for lit in literals), literals
