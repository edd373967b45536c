"""One definition of each rule: the acceptance rule of the closed loop
(`codegen.verify.compare.within_reference`) and the estimator registry
(`codegen.model.estimators.BUILDERS`) are written once, and everything else reads them."""

from __future__ import annotations

import re

import pytest

from codegen.model.estimators import BUILDERS, ESTIMATORS, hosm_estimator, sta_estimator
from codegen.verify.compare import RMS_ALLOWANCE, RMS_FACTOR, rms_limit, within_reference
from tests.conftest import ROOT

SOURCES = sorted(p for d in ("codegen", "firmware_sim", "tests") for p in (ROOT / d).rglob("*.py")
                 if p != ROOT / "tests" / "test_rules.py")
#: The acceptance rule spelt as numbers (1.01 * x + 1.0), and the registry spelt as a dict.
SPELLINGS = {
    "acceptance rule": (re.compile(r"1\.01\s*\*"), ROOT / "codegen" / "verify" / "compare.py"),
    "estimator registry": (re.compile(r"\"sta\":\s*sta_estimator,\s*\"hosm\":\s*hosm_estimator"),
                           ROOT / "codegen" / "model" / "estimators.py"),
}


@pytest.mark.parametrize("rule", SPELLINGS)
def test_a_rule_is_written_in_one_place(rule):
    pattern, home = SPELLINGS[rule]
    elsewhere = [f"{p.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}"
                 for p in SOURCES if p != home
                 for text in [p.read_text()] for m in pattern.finditer(text)]
    assert elsewhere == [], f"the {rule} written out again: {elsewhere}"


def test_the_acceptance_rule():
    """1 % of the reference's RMS error plus 1 N, and a NaN never passes."""
    assert (RMS_FACTOR, RMS_ALLOWANCE) == (1.01, 1.0)
    assert rms_limit(100.0) == pytest.approx(102.0)
    assert within_reference(102.0, 100.0) and not within_reference(102.01, 100.0)
    assert not within_reference(float("nan"), 100.0)


def test_the_registry():
    assert {"sta": sta_estimator, "hosm": hosm_estimator} == BUILDERS
    assert ESTIMATORS == ("sta", "hosm")
