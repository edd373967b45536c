"""Sensor words (issue 23, part 3): the header's configuration macros, the count maps of
[sensors], and a recording in 16-bit counts estimated as well as in SI."""

from __future__ import annotations

import re
import tempfile
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from codegen.config import config_from_dict, load_config
from codegen.errors import UserError
from codegen.model.estimators import build_models
from codegen.pipeline import fixed_programs, generate
from codegen.program import build_program
from codegen.records.counts import in_step_units, step_inputs
from codegen.verify.compare import within_reference
from codegen.verify.run import verify
from firmware_sim.runners.cortex_m import PACKAGES, missing_tools
from firmware_sim.runners.harness import build
from tests.cli.helpers import in_process, one_line_refusal
from tests.conftest import GENERATED, paper_scenario, require_debian_tools
from tests.unwrapped import unwrapped


def test_every_header_names_its_rate_and_digest(tmp_path) -> None:
    config = load_config(None)
    generate(config, tmp_path, ["float32", "float64", "q31"])
    headers = sorted(tmp_path.rglob("*_observer.h"))
    assert len(headers) == 6
    for header in headers:
        text = unwrapped(header.read_text())
        upper = header.stem.upper()
        assert f"#define {upper}_SAMPLING_HZ 2000.0 " in text
        digest = re.search(rf'#define {upper}_CONFIG_DIGEST "([0-9a-f]+)"', text).group(1)
        assert digest == config.digest()
        assert f"values digest {digest}." in text





#: The stroke on 16 bits over the declared 0.25 m; 4-20 mA pressure transmitters of 0-25 MPa
#: on a 16-bit ADC (4 mA reads 13107 of 65535 at 20 mA).
X_COUNT = 0.25 / 65535
COUNTS: dict = {"sensors": {
    "input": "counts", "word": "uint16", "x_resolution": X_COUNT,
    "x": {"counts": [0, 65535], "value": [0.0, 0.25]},
    "p_r": {"counts": [13107, 65535], "value": [0.0, 25e6]},
    "p_l": {"counts": [13107, 65535], "value": [0.0, 25e6]},
}}
NAMES = {"sta": "sta_observer", "hosm": "hosm_observer"}


def _with(**sensors: object) -> dict:
    return {"sensors": {**COUNTS["sensors"], **sensors}}


@pytest.mark.parametrize(("sensors", "said"), [
    ({"p_l": None}, "sensors.input = \"counts\" needs sensors.p_l"),
    ({"p_r": {"counts": [13107.0, 65535], "value": [0, 25e6]}}, "must be a list of two integer"),
    ({"p_r": {"counts": [65535, 65535], "value": [0, 25e6]}}, "the two counts must differ"),
    ({"p_r": {"counts": [13107, 65535]}}, "must be a table of the keys counts and value"),
    ({"p_r": {"counts": [13107, 65535], "value": [25e6, 0]}}, "does not increase"),
    ({"p_r": {"counts": [13107, 70000], "value": [0, 25e6]}}, "70000 is outside sensors.word"),
    ({"word": "int16"}, "65535 is outside sensors.word = \"int16\""),
    ({"p_r": {"counts": [0, 65535], "value": [1e6, 25e6]}}, "not all of ranges.p_r"),
    ({"x_resolution": 1e-6}, "finer than a count of sensors.x"),
    ({"word": "uint15"}, "not a known choice"),
])
def test_a_bad_count_map_is_one_line(sensors, said, tmp_path) -> None:
    raw = _with(**sensors)
    raw["sensors"] = {k: v for k, v in raw["sensors"].items() if v is not None}
    with pytest.raises(UserError, match=re.escape(said)):
        config_from_dict(raw)
    lines = [f"{k} = {v!r}".replace("'", '"') for k, v in raw["sensors"].items()
             if not isinstance(v, dict)]
    tables = [f"[sensors.{k}]\n" + "\n".join(f"{key} = {value}" for key, value in v.items())
              for k, v in raw["sensors"].items() if isinstance(v, dict)]
    (tmp_path / "c.toml").write_text("[sensors]\n" + "\n".join(lines) + "\n"
                                     + "\n".join(tables) + "\n")
    result = in_process(["generate", "--config", "c.toml", "--target", "q31", "--out", "g"],
                        tmp_path)
    assert said in one_line_refusal(result)
    assert not (tmp_path / "g").exists()


def test_the_si_digest_is_kept_and_a_map_changes_the_counts_one() -> None:
    si = config_from_dict({})
    unused = {"word": "int16", "x": {"counts": [0, 9], "value": [0.0, 1.0]}}
    assert config_from_dict({"sensors": unused}).digest() == si.digest()  # SI keeps its files
    counts = config_from_dict(COUNTS)
    other = config_from_dict(_with(p_l={"counts": [13108, 65535], "value": [0.0, 25e6]}))
    assert len({si.digest(), counts.digest(), other.digest()}) == 3


@cache
def _lowered(key: str) -> list:
    config = config_from_dict({"si": {}, "counts": COUNTS}[key])
    return fixed_programs(config, [build_program(m) for m in build_models(config)])


def test_the_counts_step_multiplies_no_more_than_the_si_one() -> None:
    """The maps fold into constants: as many products as in SI (the stroke's scale is in
    the differentiator's gains, the pressures' in u's two products); one more addition, of
    the pressures' offset, and the raw words' shifts into their working formats."""
    for before, after in zip(_lowered("si"), _lowered("counts"), strict=True):
        assert after.op_count()["mul"] == before.op_count()["mul"], after.name
        assert after.op_count()["add"] <= before.op_count()["add"] + 1
        assert [s.fmt.frac_bits for s in after.inputs] == [0, 0, 0]
        assert [s.interval.low for s in after.inputs] == [0.0, 13107.0, 13107.0]


@cache
def _generated() -> Path:
    directory = Path(tempfile.mkdtemp(prefix="smo_counts_"))
    generate(config_from_dict(COUNTS), directory, ["q31", "float32", "float64"])
    return directory


def _rms(estimate: np.ndarray, truth: np.ndarray) -> float:
    return float(np.sqrt(np.mean((estimate - truth) ** 2)))


def _force(target: str, directory: Path, estimator: str, inputs: dict) -> np.ndarray:
    lib = build(directory / target, NAMES[estimator])
    if target == "q31":
        return lib.to_float(lib.run(lib.quantize(inputs)))["force"]
    return lib.run(inputs)["force"]


@pytest.mark.parametrize("scenario", ["trapezoid", "saw"])
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
@pytest.mark.parametrize("target", ["q31", "float64", "float32"])
def test_counts_are_as_accurate_as_si_on_the_host(target, estimator, scenario) -> None:
    """The SI recording rounded to 16-bit counts (stroke, 4-20 mA pressures), through the
    counts build (cffi, the host compiler): its force RMS against the truth within 1 % + 1 N
    of the SI design's, the same target on the SI recording. float32 is held to the float64
    SI design, as tests/verify/test_equivalence.py holds float32 in SI: its friction at standstill
    wanders either way (saw, STA: 47 N in SI, 62 N in counts, float64 75 N)."""
    data = paper_scenario(scenario)
    truth = data.truth["F"]
    counts = step_inputs(config_from_dict(COUNTS), data.inputs())
    assert set(np.unique(counts["p_r"] % 1.0)) == {0.0}
    si = _rms(_force("float64" if target == "float32" else target, GENERATED, estimator,
                     data.inputs()), truth)
    got = _rms(_force(target, _generated(), estimator, counts), truth)
    assert within_reference(got, si), (got, si)


def test_counts_are_as_accurate_as_si_on_a_cortex_m0() -> None:
    """verify on the Cortex-M0 (QEMU microbit): the counts build's q31 equal to its integer
    model in every word, and its force within 1 % + 1 N of the SI design's on the host."""
    require_debian_tools(missing_tools, PACKAGES)
    data = paper_scenario("trapezoid")
    config = config_from_dict(COUNTS)
    on_core = verify(config, _generated(), "q31", data, core="m0")
    assert on_core.equivalent, [r for r in on_core.rows if not r.passed]
    si = verify(config_from_dict({}), GENERATED, "q31", data)
    for mine, theirs in zip(on_core.accuracy, si.accuracy, strict=True):
        assert within_reference(mine.score.rms, theirs.score.rms), (mine, theirs)


def test_the_conversion_rounds_to_the_nearest_count_and_clamps() -> None:
    config = config_from_dict(COUNTS)
    p = np.array([0.0, 238.0, 239.0, 25e6, 30e6, -9e6, np.nan])
    got = step_inputs(config, {"x": p * 0, "p_r": p, "p_l": p})["p_r"]
    np.testing.assert_array_equal(got[:6], [13107, 13107, 13108, 65535, 65535, 0])
    assert np.isnan(got[6])
    data = in_step_units(config, paper_scenario("trapezoid"))
    assert data.truth is paper_scenario("trapezoid").truth


def test_the_header_says_how_each_map_folds_and_what_it_rounds(tmp_path) -> None:
    """A map whose pressure offset folds into a constant its format holds exactly (4-20 mA
    on 0-25 MPa: A (o_r - n o_l) = -3371.875 N) says so; one that does not says by how much
    every force estimate is off for it."""
    text = unwrapped((_generated() / "q31" / "sta_observer.h").read_text())
    assert "no operation converts them" in text
    assert "That constant is exact in its format" in text
    assert "#define STA_OBSERVER_VELOCITY_TO_SI(w)" in text
    scale = float(re.search(r"#define STA_OBSERVER_VELOCITY_SI_PER_WORD (\S+)", text).group(1))
    bits = int(re.search(r"#define STA_OBSERVER_VELOCITY_FRAC_BITS (\d+)", text).group(1))
    assert scale == pytest.approx(X_COUNT * 2.0**-bits, rel=1e-15)

    odd = _with(p_r={"counts": [13107, 65535], "value": [0.0, 25e6]},
                p_l={"counts": [13000, 65535], "value": [0.0, 25.1e6]})
    generate(config_from_dict(odd), tmp_path, ["q31", "float32"])
    for target in ("q31", "float32"):
        notes = (tmp_path / target / "sta_observer.h").read_text()
        found = re.search(r"Not exact: that constant is rounded to its format, (\S+) N off",
                          notes)
        assert found, notes[:3000]
        assert 0.0 < float(found.group(1)) < 1e-3


def test_the_example_is_the_configuration_tested_here() -> None:
    """docs/sensors.md's example file is the configuration these tests measure."""
    example = load_config(Path(__file__).resolve().parents[2] / "examples" / "sensor_words"
                          / "config.toml")
    assert example.digest() == config_from_dict(COUNTS).digest()


def test_lengths_are_in_counts_where_the_step_counts() -> None:
    """In counts mode the validity bit's bound and the constants' notes give lengths in counts
    of the stroke sensor, the unit the step computes in; forces stay in N."""
    directory = _generated()
    header = (directory / "float32" / "sta_observer.h").read_text()
    bit = re.search(r"\|e\| exceeded (\S+)\s+(?:\*\s+)?(\w+)\s+(?:\*\s+)?within", header)
    assert bit is not None and bit.group(2) == "counts", bit
    source = (directory / "q31" / "sta_observer.c").read_text()
    assert re.search(r"conv_bound = \S+ counts\)", source)
    assert re.search(r"Ts\*k2 = \S+ counts/s,", source)
    assert re.search(r"-m = \S+ kg\*m/counts,", source)  # the mass, so that m a is in N
    si = (GENERATED / "q31" / "sta_observer.c").read_text()
    assert re.search(r"conv_bound = \S+ m\)", si) and re.search(r"Ts\*k2 = \S+ m/s,", si)
