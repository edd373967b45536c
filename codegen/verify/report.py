"""A verification as a table, as JSON, and as the JUnit XML that GitLab, Jenkins and GitHub's
test reporters read (one test suite per estimator, one test case per output, status word and
state field, and one for the requirement [accuracy] where it is checked). The accuracy result
has lines and test cases of its own, apart from the equivalence result."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import asdict
from typing import Any

from codegen.config import AccuracyConfig
from codegen.design.score import required, verdict
from codegen.quoting import printable
from codegen.verify.compare import Row
from codegen.verify.run import Accuracy, Verification

#: The JUnit test case of the requirement, in each estimator's suite.
ACCURACY_CASE = "accuracy against [accuracy]"


def _where(row: Row) -> str:
    """The first failing sample, counted from 0 as the C test bench counts it. A state row
    names the sample whose step computed the wrong next state; the outputs that state feeds,
    which a test bench sees, are the next sample's."""
    if row.passed:
        return "-"
    what = "; the next state its step computed" if row.field.startswith("state ") else ""
    return f"sample {row.first} (t = {row.first_time:.6g} s{what})"


def text(result: Verification, seconds: float) -> str:
    """One table per estimator: max and RMS difference, first failing sample, pass/fail."""
    lines = [f"verify {result.target} on {result.core}: {result.directory} against "
             f"{result.recording} ({result.samples} samples), {seconds:.2f} s"]
    for estimator in dict.fromkeys(r.estimator for r in result.rows):
        rows = [r for r in result.rows if r.estimator == estimator]
        lines += ["", f"{estimator}: {'PASS' if all(r.passed for r in rows) else 'FAIL'}",
                  "| field | max abs diff | RMS diff | unit | first failing sample | allowed "
                  "| result |", "|---|---|---|---|---|---|---|"]
        lines += [f"| {r.field} | {r.max_diff:.4g} | {r.rms_diff:.4g} | {r.unit or '-'} | "
                  f"{_where(r)} | {r.limit} | {'pass' if r.passed else 'FAIL'} |" for r in rows]
    failed = [r for r in result.rows if not r.passed]
    lines.append("")
    lines.append("PASS: every field equal within its limit" if not failed else
                 f"FAIL: {len(failed)} field(s) differ, first: {failed[0].estimator} "
                 f"{failed[0].field} at {_where(failed[0])}")
    lines += [accuracy_line(a, result.requirement) for a in result.accuracy]
    if result.unchecked is not None and result.requirement.required:
        lines.append(f"accuracy: {result.unchecked}")
    return "\n".join(lines)


def accuracy_line(accuracy: Accuracy, requirement: AccuracyConfig) -> str:
    """One estimate against the true load: PASS or FAIL against [accuracy] when checked
    (with the missed requirements), the figures alone when not."""
    figures = accuracy.score.text()
    if not accuracy.checked:
        return f"accuracy of {accuracy.estimator} against the true load: {figures}"
    said = verdict(requirement, accuracy.misses)
    return (f"ACCURACY {'PASS' if accuracy.passed else 'FAIL'}: {accuracy.estimator}: "
            f"{said}; figures: {figures}")


def figures(result: Verification, seconds: float) -> dict[str, Any]:
    """The verification as JSON-ready values."""
    return {"target": result.target, "core": result.core, "directory": str(result.directory),
            "recording": result.recording, "samples": result.samples, "seconds": seconds,
            "passed": result.passed, "equivalent": result.equivalent,
            "rows": [{**asdict(r), "passed": r.passed} for r in result.rows],
            "accuracy": {"requirement": required(result.requirement) or None,
                         "unchecked": result.unchecked, "passed": result.accurate,
                         "estimators": [{"estimator": a.estimator, "figures": a.score.as_dict(),
                                         "checked": a.checked, "passed": a.passed,
                                         "misses": a.misses} for a in result.accuracy]}}


def junit(result: Verification, seconds: float) -> str:
    """JUnit XML: <testsuites> of one <testsuite> per estimator."""
    checked = [a for a in result.accuracy if a.checked]
    suites = ET.Element("testsuites", name=f"smo-codegen verify {result.target}",
                        tests=str(len(result.rows) + len(checked)),
                        failures=str(sum(not r.passed for r in result.rows)
                                     + sum(not a.passed for a in checked)),
                        time=f"{seconds:.3f}")
    for estimator in dict.fromkeys(r.estimator for r in result.rows):
        rows = [r for r in result.rows if r.estimator == estimator]
        mine = [a for a in checked if a.estimator == estimator]
        suite = ET.SubElement(suites, "testsuite", name=f"{estimator}.{result.target}."
                              f"{result.core}", tests=str(len(rows) + len(mine)),
                              failures=str(sum(not r.passed for r in rows)
                                           + sum(not a.passed for a in mine)))
        for r in rows:
            case = ET.SubElement(suite, "testcase", classname=f"{estimator}.{result.target}",
                                 name=r.field)
            if not r.passed:
                failure = ET.SubElement(case, "failure", message=f"{r.field} differs first at "
                                        f"{_where(r)}: max abs diff {r.max_diff:.6g} {r.unit}",
                                        type="mismatch")
                counted = (f" ({r.samples} values of it compared)"
                           if r.samples != result.samples else "")
                failure.text = (f"max abs diff {r.max_diff:.6g}, RMS {r.rms_diff:.6g} {r.unit}"
                                f", allowed: {r.limit}, over {result.samples} samples of "
                                f"{printable(result.recording)}{counted}")
        for a in mine:
            case = ET.SubElement(suite, "testcase", classname=f"{estimator}.{result.target}",
                                 name=ACCURACY_CASE)
            if not a.passed:
                failure = ET.SubElement(case, "failure", message="; ".join(a.misses),
                                        type="accuracy")
                failure.text = (f"{a.score.text()}; required: {required(result.requirement)}; "
                                f"on {printable(result.recording)}")
    ET.indent(suites)
    return ET.tostring(suites, encoding="unicode", xml_declaration=True) + "\n"
