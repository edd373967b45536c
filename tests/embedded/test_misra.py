"""Cppcheck's MISRA C:2012 addon on the generated code finds exactly the deviations that
docs/MISRA.md lists, per rule and target (see that file)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from collections import Counter
from pathlib import Path

import pytest

from tests.conftest import GENERATED, ROOT

TARGETS = ("float64", "float32", "q31")
ROW = re.compile(r"^\| (\d+\.\d+) \| (advisory|required|mandatory) \| (\d+) \| (\d+) \| (\d+) \| "
                 r"(.+) \|$", re.M)


def _listed() -> dict[tuple[str, str], int]:
    rows = ROW.findall((ROOT / "docs" / "MISRA.md").read_text())
    assert rows, "docs/MISRA.md lost its table"
    listed = {}
    for rule, category, *counts, reason in rows:
        assert len(reason) > 40, f"rule {rule}: the reason is missing"
        assert category != "mandatory", f"rule {rule} is mandatory: it cannot be deviated"
        listed.update({(rule, t): int(n) for t, n in zip(TARGETS, counts, strict=True) if n != "0"})
    return listed


def _found() -> dict[tuple[str, str], int]:
    """The findings per (rule, target), on a copy of generated/: cppcheck's addon writes its
    .dump and .ctu-info files beside each source, where the test of generated/ would see them."""
    found: Counter = Counter()
    with tempfile.TemporaryDirectory() as scratch:
        for target in TARGETS:
            copy = Path(scratch) / target
            shutil.copytree(GENERATED / target, copy)
            findings = set()
            for source in sorted(copy.glob("*.c")):
                result = subprocess.run(
                    ["cppcheck", "--addon=misra", "--std=c99", "--quiet",
                     "--template={file}:{line}:{id}", f"-I{copy}", str(source)],
                    capture_output=True, text=True, check=False)
                assert result.returncode == 0, result.stderr
                findings |= set(re.findall(r"^(.+?):(\d+):misra-c2012-(\d+\.\d+)$",
                                           result.stderr, re.M))
            found.update((rule, target) for _, _, rule in findings)
    return dict(found)


def _cppcheck_or_skip() -> None:
    """cppcheck, or a skip that says how to install it (a failure in CI, which installs it
    and sets SMO_REQUIRE_EMBEDDED)."""
    if shutil.which("cppcheck") is None:
        if os.environ.get("SMO_REQUIRE_EMBEDDED"):
            pytest.fail("cppcheck is missing")
        pytest.skip("cppcheck is missing; install it with: apt-get install -y cppcheck")


@pytest.mark.slow  # cppcheck's MISRA addon over every generated file, one process each
def test_findings_are_exactly_the_listed_deviations():
    _cppcheck_or_skip()
    assert _found() == _listed()
