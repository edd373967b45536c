"""`smo-codegen verify` and the generated test bench (`generate --testbench`): they pass on
the generated C, on the host and on the emulated cores, and fail, saying where, on copies in
which one bit of one constant is changed (an equivalence check that cannot fail proves
nothing). Bad input: exit 2, one line, nothing written."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from codegen.cli.smo_codegen import main
from codegen.config import config_from_dict
from codegen.model.estimators import build_models
from codegen.pipeline import generate
from codegen.records.recording import save_csv
from codegen.verify.directory import Found
from codegen.verify.host import HostRunner
from codegen.verify.run import verify
from codegen.verify.testbench import DEFAULT_SAMPLES
from firmware_sim.runners import pil
from firmware_sim.runners.bare_metal import absent_tools
from firmware_sim.runners.cortex_m import PACKAGES, missing_tools
from firmware_sim.world.envelope_scenarios import ENVELOPE_SCENARIOS
from firmware_sim.world.scenarios import PAPER_SCENARIOS
from tests.conftest import ROOT, default_config, require_debian_tools

TARGETS = ("float64", "float32", "q31")
NAMES = ("sta_observer", "hosm_observer")
CMAKE = ("cmake",)


def _cmake() -> None:
    require_debian_tools(lambda: absent_tools(("cmake", "ctest"), {}, CMAKE), CMAKE)


def _cores() -> None:
    require_debian_tools(missing_tools, PACKAGES)


@cache
@cache
def _fresh(target: str) -> Path:
    """What `generate --target T` writes today (generated/ may lag behind a generator change
    that another commit regenerates), once per process: the tests read it or copy it."""
    out = Path(tempfile.mkdtemp(prefix=f"smo-verify-{target}-"))
    generate(default_config(), out, [target])
    return out


@cache
def _recording(seconds: float = 1.0) -> Path:
    """The trapezoid scenario's first seconds through codegen.records.recording.save_csv."""
    path = Path(tempfile.mkdtemp(prefix="smo-recording-")) / "trapezoid.csv"
    save_csv(PAPER_SCENARIOS["trapezoid"](default_config(), duration=seconds), path)
    return path


def _verify(capsys, *args: str) -> tuple[int, str, str]:
    status = main(["verify", *args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


# --- verify ---------------------------------------------------------------------------------

@pytest.mark.parametrize("target", TARGETS)
def test_verify_passes_on_a_saved_recording_with_json_and_junit(target, tmp_path, capsys):
    report = tmp_path / "verify.xml"
    status, out, _ = _verify(capsys, "--generated", str(_fresh(target)), "--target", target,
                             "--recording", str(_recording()), "--junit", str(report),
                             "--json")
    figures = json.loads(out)
    assert status == 0 and figures["passed"] and figures["samples"] == 2000
    fields = {(r["estimator"], r["field"]) for r in figures["rows"]}
    for name in NAMES:
        assert {(name, f) for f in ("force", "velocity", "acceleration", "friction",
                                    "status")} <= fields
    suites = ET.parse(report).getroot()
    assert suites.tag == "testsuites" and suites.get("failures") == "0"
    assert [s.get("name") for s in suites] == [f"{n}.{target}.host" for n in NAMES]
    cases = {(s.get("name").split(".")[0], c.get("name")) for s in suites for c in s}
    assert cases == fields and int(suites.get("tests")) == len(figures["rows"])
    if target != "q31":  # the recording has the truth: the closed-loop accuracy is a row
        assert any(f.startswith("force - true load") for _, f in fields)


@pytest.mark.parametrize(("target", "core"), [("q31", "m0"), ("float32", "m4"),
                                              ("float64", "m3")])
def test_verify_passes_on_an_emulated_core(target, core):
    _cores()
    data = ENVELOPE_SCENARIOS["fast"].make(default_config(), 0.5)
    result = verify(default_config(), _fresh(target), target, data, core)
    assert result.passed, [r for r in result.rows if not r.passed]
    assert result.core == core and len(result.rows) > 10


@pytest.mark.slow
@pytest.mark.spread  # 24 runs of 40000 samples, most of them emulated: each on any worker
@pytest.mark.parametrize("scenario", ["trapezoid", "saw"])
@pytest.mark.parametrize("core", ["host", "m0", "m3", "m4"])
@pytest.mark.parametrize("target", TARGETS)
def test_verify_passes_on_the_paper_scenarios_everywhere(target, core, scenario, capsys):
    if core != "host":
        _cores()
    status, out, _ = _verify(capsys, "--generated", str(_fresh(target)), "--target", target,
                             "--scenario", scenario, "--core", core)
    assert status == 0, out
    assert out.count(": PASS") == 2 and "40000 samples" in out


def test_verify_takes_a_firmware_tree_with_its_own_files_and_a_test_bench(tmp_path, capsys):
    """DIR itself holding the target's files, beside the firmware's own C (never compiled by
    verify) and a generated test bench with its vectors."""
    tree = tmp_path / "firmware"
    shutil.copytree(_testbench("float32", 400), tree)
    (tree / "main.c").write_text("#error the firmware's own file is not verify's\n")
    status, out, _ = _verify(capsys, "--generated", str(tree), "--target", "float32",
                             "--recording", str(_recording()))
    assert status == 0 and out.count(": PASS") == 2, out


def test_a_mismatched_configuration_is_refused_with_one_line(tmp_path, capsys):
    (tmp_path / "other.toml").write_text("[sta]\nL = 3.0\n")
    report = tmp_path / "verify.xml"
    status, out, err = _verify(capsys, "--generated", str(_fresh("q31")), "--target", "q31",
                               "--config", str(tmp_path / "other.toml"), "--junit",
                               str(report))
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1
    assert "digest" in err and "regenerate" in err and not report.exists()


@pytest.mark.parametrize("case", ["missing source", "no estimator", "wrong target",
                                  "not a directory"])
def test_a_bad_generated_directory_is_refused_with_one_line(case, tmp_path, capsys):
    """A malformed recording is refused by verify as by simulate and tune
    (tests/cli/test_refusals.py)."""
    copy = tmp_path / "generated"
    shutil.copytree(_fresh("float32"), copy)
    recording = _recording()
    target = "float32"
    if case == "missing source":
        (copy / "float32" / "hosm_observer.c").unlink()
    elif case == "no estimator":
        for path in (copy / "float32").iterdir():
            path.unlink()
    elif case == "wrong target":
        target = "float64"
        (copy / "float32").rename(copy / "float64")
    elif case == "not a directory":
        copy = tmp_path / "nothing"
    status, out, err = _verify(capsys, "--generated", str(copy), "--target", target,
                               "--recording", str(recording))
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    expected = {"missing source": "hosm_observer.c: missing", "no estimator": "no estimator",
                "wrong target": "generated for target float32",
                "not a directory": "not a directory"}[case]
    assert expected in err


# --- mutation: one bit of one constant -------------------------------------------------------

_INTEGER = re.compile(r"(?<![\w.])(\d{3,})(?![\w.])")
_FLOAT = re.compile(r"(?<![\w.])(\d+\.\d+(?:e[-+]?\d+)?)f(?![\w.])")


def _mutants(source: str, name: str, target: str):
    """Copies of the text of NAME.c with one bit of one literal of NAME_step changed, in the
    order the literals appear: q31 integers of at least 3 digits get their fourth bit from the
    top flipped; float32 literals their mantissa bit 19 (about 6 %)."""
    body = source.index(f"void {name}_step(")
    pattern = _INTEGER if target == "q31" else _FLOAT
    for match in pattern.finditer(source, body):
        text = match.group(1)
        if target == "q31":
            value = int(text)
            new = str(value ^ (1 << max(value.bit_length() - 4, 0)))
        else:
            bits = np.array([float(text)], dtype=np.float32).view(np.uint32) ^ np.uint32(1 << 19)
            new = repr(float(bits.view(np.float32)[0]))
        yield (f"{text} -> {new} at offset {match.start()}",
               source[:match.start(1)] + new + source[match.end(1):])


@cache
def _live_mutant(target: str, name: str = "sta_observer") -> tuple[str, str]:
    """(where, text) of the first mutant of NAME.c, as `generate` writes it, that changes any
    output of the host build on a second of the trapezoid scenario (an equivalent mutant is
    no test of a checker). Liveness is judged by the C itself, never by verify or the test
    bench."""
    directory = _fresh(target) / target
    model = next(m for m in build_models(default_config()) if m.name == name)
    original = HostRunner(Found(model, directory / f"{name}.h", directory / f"{name}.c"), [])
    data = PAPER_SCENARIOS["trapezoid"](default_config(), duration=1.0)
    inputs = original.quantize(data.inputs())
    expected, _ = original.trace(inputs)
    for where, text in _mutants((directory / f"{name}.c").read_text(), name, target):
        copy = _copy_with(directory, name, text)
        runner = HostRunner(Found(model, copy / f"{name}.h", copy / f"{name}.c"), [])
        outputs, _ = runner.trace(inputs)
        if any(not np.array_equal(outputs[f], expected[f]) for f in expected):
            return where, text
    raise AssertionError(f"no literal of {name}_step changes an output: no mutant to test")


def _copy_with(directory: Path, name: str, text: str) -> Path:
    """A copy of `directory` whose NAME.c is `text`."""
    copy = Path(tempfile.mkdtemp(prefix="smo-mutant-")) / directory.name
    shutil.copytree(directory, copy)
    (copy / f"{name}.c").write_text(text)
    return copy


@pytest.mark.parametrize("target", ["q31", "float32"])
def test_verify_fails_on_a_mutated_copy_and_says_where(target, tmp_path, capsys):
    where, text = _live_mutant(target)
    copy = _copy_with(_fresh(target) / target, "sta_observer", text)
    report = tmp_path / "verify.xml"
    status, out, _ = _verify(capsys, "--generated", str(copy), "--target", target,
                             "--recording", str(_recording()), "--junit", str(report))
    assert status == 1, (where, out)
    assert "sta_observer: FAIL" in out and "hosm_observer: PASS" in out
    first = re.search(r"FAIL: \d+ field\(s\) differ, first: sta_observer (.+) at sample (\d+) "
                      r"\(t = ([\d.e-]+) s\)", out)
    assert first, out
    if target == "float32":  # a 6 % change of a coefficient costs accuracy too
        assert re.search(r"\| force - true load \(closed loop\) \|.*\| FAIL \|", out), out
    failures = ET.parse(report).getroot().findall(".//failure")
    assert failures and all("differs first at sample" in f.get("message") for f in failures)
    samples = re.search(r"\((\d+) samples\)", out.splitlines()[0]).group(1)
    assert all(f" over {samples} samples of " in f.text for f in failures), samples
    cases = ET.parse(report).getroot().findall(".//testcase")
    states = [c.find("failure") for c in cases
              if c.get("name").startswith("state ") and c.find("failure") is not None]
    assert all("the next state its step computed" in f.get("message") for f in states)


@pytest.mark.parametrize(("target", "core"), [("q31", "m4"), ("float32", "m0")])
def test_verify_on_a_core_fails_on_a_mutated_copy(target, core):
    _cores()
    copy = _copy_with(_fresh(target) / target, "sta_observer", _live_mutant(target)[1])
    data = PAPER_SCENARIOS["trapezoid"](default_config(), duration=0.5)
    result = verify(default_config(), copy, target, data, core)
    failed = {(r.estimator, r.field) for r in result.rows if not r.passed}
    assert failed and {e for e, _ in failed} == {"sta_observer"}


@pytest.mark.parametrize("target", [pytest.param("q31", marks=pytest.mark.slow), "float32"])
def test_the_testbench_fails_on_a_mutated_copy_and_says_where(target, tmp_path):
    _cmake()
    where, text = _live_mutant(target)
    copy = _copy_with(_testbench(target, 400), "sta_observer", text)
    done = _ctest(copy, tmp_path / "build")
    assert done.returncode != 0, where
    assert re.search(r"sta_observer " + target + r": FAIL: .+ differs first at sample \d+ "
                     r"\(t = [\d.]+ s\)", done.stdout), done.stdout
    line = re.search(r"sta_observer " + target + r": FAIL: .+ differs first.*", done.stdout)[0]
    # the words and, beside them, the unit's values; a status word in hexadecimal
    assert re.search(r"allowed \S+ \(\S+ (N|m/s|m/s\^2)?, expected \S+ \1\)$", line) or \
        re.search(r"got 0x[0-9a-f]+, expected 0x[0-9a-f]+ \(STA_OBSERVER_STATUS_\* bits\)$",
                  line), line
    assert re.search(r"hosm_observer_" + target + r" \.+\s+Passed", done.stdout), done.stdout


# --- the test bench -------------------------------------------------------------------------

@cache
def _testbench(target: str, samples: int) -> Path:
    out = Path(tempfile.mkdtemp(prefix=f"smo-testbench-{samples}-"))
    assert main(["generate", "--target", target, "--out", str(out), "--testbench",
                 "--recording", str(_recording()), "--samples", str(samples)]) == 0
    return out / target


def _ctest(source: Path, build: Path) -> subprocess.CompletedProcess:
    for command in (["cmake", "-S", str(source), "-B", str(build)],
                    ["cmake", "--build", str(build)]):
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stdout + done.stderr
    return subprocess.run(["ctest", "--test-dir", str(build), "--output-on-failure"],
                          capture_output=True, text=True, check=False)


@pytest.mark.parametrize("target", TARGETS)
def test_the_testbench_builds_with_cmake_and_passes_under_ctest(target, tmp_path):
    _cmake()
    bench = _testbench(target, 400)
    names = {p.name for p in bench.iterdir()}
    assert {"CMakeLists.txt", *(f"{n}{s}" for n in NAMES for s in ("_testbench.c",
                                                                     "_vectors.h",
                                                                     "_vectors.c"))} <= names
    done = _ctest(bench, tmp_path / "build")
    assert done.returncode == 0, done.stdout
    assert "100% tests passed, 0 tests failed out of 2" in done.stdout
    run = subprocess.run([str(tmp_path / "build" / "sta_observer_testbench")],
                         capture_output=True, text=True, check=False)
    assert run.returncode == 0 and run.stdout == f"sta_observer {target}: PASS, 400 samples\n"


@pytest.mark.parametrize(("target", "core"), [("q31", "m4"), ("q31", "m0"), ("float32", "m4"),
                                              ("float32", "m0")])
def test_the_testbench_passes_on_an_emulated_core(target, core):
    _cores()
    for name in NAMES:
        code, text = pil.run_testbench(pil.testbench_program(core, name,
                                                             _testbench(target, 400)))
        assert code == 0 and text == f"{name} {target}: PASS, 400 samples\n", text


def test_the_testbench_fails_on_a_core_on_a_mutated_copy():
    _cores()
    where, text = _live_mutant("q31")
    copy = _copy_with(_testbench("q31", 400), "sta_observer", text)
    code, text = pil.run_testbench(pil.testbench_program("m0", "sta_observer", copy))
    assert code != 0 and "sta_observer q31: FAIL:" in text and "differs first at" in text, where


@pytest.mark.slow
def test_plain_generate_is_unchanged_by_the_testbench_option(tmp_path):
    assert main(["generate", "--target", "q31", "--out", str(tmp_path / "plain")]) == 0
    assert main(["generate", "--target", "q31", "--out", str(tmp_path / "bench"), "--testbench",
                 "--samples", "50"]) == 0
    for path in (tmp_path / "plain" / "q31").iterdir():
        assert (tmp_path / "bench" / "q31" / path.name).read_bytes() == path.read_bytes()
    extra = {p.name for p in (tmp_path / "bench" / "q31").iterdir()} - {
        p.name for p in (tmp_path / "plain" / "q31").iterdir()}
    assert extra == {"CMakeLists.txt", *(f"{n}{s}" for n in NAMES
                                         for s in ("_testbench.c", "_vectors.h", "_vectors.c"))}
    assert DEFAULT_SAMPLES == 2000
    for target in TARGETS:  # the committed C targets carry no test bench
        names = {p.name for p in (ROOT / "generated" / target).iterdir()}
        assert not names & extra, names & extra


@pytest.mark.parametrize(("args", "message"), [
    (["--samples", "100"], "use them with --testbench"),
    (["--testbench", "--samples", "1"], "--samples 1: allowed: 2 or more"),
    (["--testbench", "--recording", "/nonexistent.csv"], "/nonexistent.csv"),
])
def test_bad_testbench_options_are_refused_and_nothing_is_written(args, message, tmp_path,
                                                                  capsys):
    out = tmp_path / "out"
    assert main(["generate", "--target", "float32", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and not out.exists()


# --- docs/ci.md's CI job ----------------------------------------------------------------------

@pytest.mark.slow
def test_the_readme_ci_job_runs_as_written(tmp_path, monkeypatch):
    """The script of "A complete CI job", in a directory with a configuration of the user's
    own, a recording of it and the committed generated/; then again with one bit changed in
    the committed C, where it must fail."""
    _cmake()
    readme = (ROOT / "docs" / "ci.md").read_text()
    block = readme.split("<!-- ci-example: run by tests/cli/test_verify.py -->\n```sh\n", 1)[1]
    script = tmp_path / "check-estimators.sh"
    script.write_text(block.split("```", 1)[0])
    (tmp_path / "smo.toml").write_text("[sta]\nL = 2.5\n[sampling]\nfs = 1000.0\n")
    config = config_from_dict({"sta": {"L": 2.5}, "sampling": {"fs": 1000.0}})
    save_csv(PAPER_SCENARIOS["trapezoid"](config, duration=2.0), tmp_path / "rig.csv")
    # committed as the user's repository generates it: from its root, the path as written
    # (the preamble's regenerate line carries it)
    monkeypatch.chdir(tmp_path)
    assert main(["generate", "--target", "q31", "--config", "smo.toml", "--out",
                 "generated"]) == 0
    done = subprocess.run(["sh", str(script)], cwd=tmp_path, capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "100% tests passed" in done.stdout
    assert ET.parse(tmp_path / "verify-q31.xml").getroot().get("failures") == "0"
    committed = tmp_path / "generated" / "q31" / "sta_observer.c"
    committed.write_text(next(_mutants(committed.read_text(), "sta_observer", "q31"))[1])
    done = subprocess.run(["sh", str(script)], cwd=tmp_path, capture_output=True, text=True,
                          check=False)
    assert done.returncode != 0 and "sta_observer.c" in done.stdout
