"""The PLC targets: generated ST parsed by blark and executed by firmware_sim/runners/st_executor.py
(from the parse tree, REAL in float32, LREAL in float64) against the float64 reference one
step at a time and against the truth in closed loop; the test benches; PLCopen XML."""

from __future__ import annotations

import re
from functools import cache

import numpy as np
import pytest
import sympy as sp
from lxml import etree

from codegen.model.estimators import BUILDERS
from codegen.pipeline import generate
from codegen.reference import run_reference
from codegen.targets.st.backend import LREAL_FRACTION, TESTBENCH_SAMPLES
from codegen.verify.compare import within_reference
from codegen.verify.tolerance import per_step_tolerance
from firmware_sim.runners.st_executor import (
    EstimatorBlock,
    Library,
    StError,
    load_block,
    run_testbench,
)
from firmware_sim.world.scenarios import (
    MoveAndHold,
    simulate,
    st_bench_scenario,
    trapezoid_load,
)
from tests.conftest import ESTIMATOR_NAMES, GENERATED, OUTPUTS, model, paper_scenario, reference
from tests.model.test_custom_friction import LAW

TARGETS = {"st-lreal": "LREAL", "st-real": "REAL"}
SCENARIOS = ["trapezoid", "saw"]
TC6 = "{http://www.plcopen.org/xml/tc6_0201}"


@cache
def block(target: str, estimator: str) -> EstimatorBlock:
    return load_block(str(GENERATED / target / f"{ESTIMATOR_NAMES[estimator]}.st"),
                      TARGETS[target])


def _source(target: str, name: str) -> str:
    return (GENERATED / target / name).read_text()


def test_the_targets_are_committed():
    for target in TARGETS:
        names = sorted(p.name for p in (GENERATED / target).iterdir())
        assert names == sorted(f"{n}{suffix}" for n in ESTIMATOR_NAMES.values()
                               for suffix in (".st", ".xml", "_testbench.st", ".TcPOU",
                                             "_testbench.TcPOU"))


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_block_interface_and_language(target, estimator):
    """Exactly the interface of the issue, plain second-edition ST, standard functions only."""
    unit = block(target, estimator).unit
    t = TARGETS[target]
    sections = {s: {n: v.type for n, v in unit.variables.items() if v.section == s}
                for s in ("input", "output")}
    assert sections["input"] == {"enable": "BOOL", "x": t, "p_r": t, "p_l": t,
                                 "reset": "BOOL"}
    assert sections["output"] == {"valid": "BOOL", "error": "BOOL", "errorid": "WORD",
                                  "force": t, "velocity": t, "acceleration": t,
                                  "friction": t, "status": "DWORD"}
    constants = {n: v.initial for n, v in unit.variables.items() if v.section == "constant"}
    assert constants == {"status_input_clamped": 1, "status_non_finite_input": 4,
                         "status_not_converged": 8, "status_invalid": 0xD,
                         "error_non_finite_input": 4}
    text = _source(target, f"{ESTIMATOR_NAMES[estimator]}.st")
    calls = set(re.findall(r"\b([A-Z_]+)\(", text))
    assert calls <= {"SQRT", "EXP", "LN", "ABS"}
    for forbidden in ("METHOD", "{attribute", "{", "SEL(", "#pragma", "__", "REF_TO"):
        assert forbidden not in text


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_one_step_from_the_reference_state(target, estimator, scenario):
    """LREAL within 1e-12 of each field's scale; REAL within the C float32 target's bound."""
    ref = reference(estimator, scenario)
    states = {name: values[:, 0] for name, values in ref.states.items()}
    data = paper_scenario(scenario)
    out, after = block(target, estimator).one_step(states, data.inputs())
    np.testing.assert_array_equal(out["status"], ref.status[:, 0])
    expected = {field: ref.outputs[field][:, 0] for field in OUTPUTS}
    if target == "st-real":  # the C float32 target's bound (codegen/verify/tolerance.py)
        allowed = per_step_tolerance("float32", model(estimator), data.inputs(), expected,
                                     states)
    else:
        allowed = {f: 1e-12 * max(float(np.max(np.abs(v))), 1.0)
                   for f, v in {**expected, **states}.items()}
    for field in OUTPUTS:
        excess = np.abs(out[field] - expected[field]) - allowed[field]
        assert np.max(excess) <= 0, (field, int(np.argmax(excess)), np.max(excess))
    for name, values in states.items():
        excess = np.abs(after[name][:-1] - values[1:]) - np.broadcast_to(
            allowed[name], values.shape)[:-1]
        assert np.max(excess) <= 0, (name, int(np.argmax(excess)), np.max(excess))


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_closed_loop_accuracy_against_the_truth(target, estimator, scenario):
    data = paper_scenario(scenario)
    out = block(target, estimator).run(data.inputs())
    truth = data.truth["F"]
    err_st = np.sqrt(np.mean((out["force"] - truth) ** 2))
    err_ref = np.sqrt(np.mean((reference(estimator, scenario).outputs["force"][:, 0]
                               - truth) ** 2))
    assert within_reference(err_st, err_ref), (err_st, err_ref)


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_testbench_passes_in_the_executor(target, estimator):
    name = ESTIMATOR_NAMES[estimator]
    final = run_testbench(_source(target, f"{name}.st"), _source(target, f"{name}_testbench.st"))
    assert final["done"] and final["passed"] and final["first_failure"] == 0
    assert final["k"] == TESTBENCH_SAMPLES + 1
    text = _source(target, f"{name}_testbench.st")
    windows = re.findall(r"\* Samples (\d+)\.\.(\d+)", text)  # listed in the file's header
    assert windows[0][0] == "1" and windows[-1][1] == str(TESTBENCH_SAMPLES)
    assert len(windows) == (1 if target == "st-lreal" else 2)


def _bench_constants(text: str) -> dict[str, float]:
    return {m[0]: float(m[1]) for m in re.findall(r"(\w+_TOL_\w+) : L?REAL := L?REAL#([^;]+);",
                                                  text)}


def test_absolute_tolerances_are_fractions_of_the_peak_without_a_floor():
    """LREAL: ABS_TOL = 1e-6 of each output's peak over the bench, also below 1 (velocity's
    peak is 0.21 m/s): no hidden max(peak, 1)."""
    from codegen.targets.st.backend import testbench_vectors
    from codegen.targets.st.printer import LREAL
    from firmware_sim.world.scenarios import st_bench_scenario
    from tests.conftest import default_config

    _, expected, _ = testbench_vectors(model("sta"), st_bench_scenario(default_config()), LREAL)
    constants = _bench_constants(_source("st-lreal", "sta_observer_testbench.st"))
    for field, values in expected.items():
        peak = float(np.max(np.abs(values)))
        assert constants[f"ABS_TOL_{field.upper()}"] == pytest.approx(LREAL_FRACTION * peak,
                                                                      rel=1e-12), field
    assert constants["ABS_TOL_VELOCITY"] < 1e-6


def _bench_of(config_text: str, estimator: str, target: str) -> dict:
    from codegen.config import config_from_dict, read_toml
    from codegen.pipeline import render_all

    config = config_from_dict(read_toml(config_text, "test"), "test")
    files = {str(k): v for k, v in render_all(config, [target], estimator,
                                              st_bench=st_bench_scenario(config)).items()}
    name = ESTIMATOR_NAMES[estimator]
    return run_testbench(files[f"{target}/{name}.st"], files[f"{target}/{name}_testbench.st"])


@pytest.mark.parametrize(("config_text", "estimator"), [
    ("[hosm]\norder = 3\n", "hosm"),  # failed at sample 1796 with the old fixed fractions
    pytest.param("[hosm]\norder = 5\n", "hosm", marks=pytest.mark.slow),
    pytest.param("[sampling]\nfs = 1000.0\n", "sta", marks=pytest.mark.slow),
    pytest.param("[sampling]\nfs = 1000.0\n", "hosm", marks=pytest.mark.slow)])
def test_the_real_bench_passes_its_correct_block_on_other_configurations(config_text, estimator):
    final = _bench_of(config_text, estimator, "st-real")
    assert final["done"] and final["passed"], (final["first_failure"], final["failures"])


#: The constants a PLC engineer may get wrong in sta_observer, each as (a pattern whose
#: group 1 is the literal's number, the factor it is changed by); `_NOTE` is the note of what
#: a number stands for that the printer writes after it, `(* fr_dt*sigma/tau *)`.
_NOTE = r"\s+\(\* [^()]*? \*\)"
MUTATIONS = {
    "area": (rf"L?REAL#(0\.0013){_NOTE}\*p_r_in", 1.1),
    "k2 step": (rf"#(0\.0017050*\d*){_NOTE}\*sg\s+\+\s+x2_hat", 1.1),
    "mass 1.87": (rf"-L?REAL#(1\.7){_NOTE}\*chi_bar", 1.1),
    "mass 3.4": (rf"-L?REAL#(1\.7){_NOTE}\*chi_bar", 2.0),
    "viscous": (rf"#(35\.0){_NOTE}\*x2_hat", 2.0),
    "3.41 sg": (rf"#(3\.410*\d*){_NOTE}\*sg", 1.1),
    "Stribeck 135": (rf"#(135\.0){_NOTE}\s+\+", 1.1),
    "Stribeck 225": (rf"#(225\.0){_NOTE}\*EXP", 1.1),
}


def _mutated(text: str, mutation: str = "area") -> str:
    """One constant changed by its factor."""
    pattern, factor = MUTATIONS[mutation]
    matches = list(re.finditer(pattern, text))
    assert len(matches) == 1, f"{mutation}: the constant is not where the mutation expects it"
    start, end = matches[0].span(1)
    return text[:start] + repr(float(matches[0].group(1)) * factor) + text[end:]


#: Two run in the quick suite; all run in CI (each a new block for blark, 2-3 s).
QUICK_MUTATIONS = {("st-real", "mass 1.87"), ("st-lreal", "viscous")}


@pytest.mark.parametrize(("target", "mutation"), [
    (t, m) if (t, m) in QUICK_MUTATIONS else pytest.param(t, m, marks=pytest.mark.slow)
    for t in TARGETS for m in MUTATIONS])
def test_a_wrong_constant_fails_the_test_bench(target, mutation):
    bench = _source(target, "sta_observer_testbench.st")
    final = run_testbench(_mutated(_source(target, "sta_observer.st"), mutation), bench)
    assert final["done"] and not final["passed"] and final["first_failure"] >= 1


_COMMENTS = re.compile(r"\(\*.*?\*\)", re.S)


@pytest.mark.parametrize("target", TARGETS)
def test_every_real_literal_reads_in_single_precision_and_none_is_at_an_edge(target):
    """OpenPLC's and Beremiz's compiler reads real literals in single precision and refuses
    LREAL#1.7976931348623157E308; a decimal above FLT_MAX may be refused by a compiler that
    checks the range before rounding. So every literal of both targets is finite as a
    float32, none within a factor 1e6 of FLT_MAX, and the finiteness test is v - v = 0."""
    from decimal import Decimal

    limit = Decimal(float(np.finfo(np.float32).max)) / Decimal(10**6)
    for path in sorted((GENERATED / target).glob("*.st")):
        text = path.read_text()
        numbers = re.findall(r"\b\d+\.\d+(?:E[+-]?\d+)?", _COMMENTS.sub("", text))
        assert numbers, path
        assert max(Decimal(n) for n in numbers) <= limit, path
        assert "E308" not in text and "E38" not in text, path
        if "testbench" not in path.name:
            t = TARGETS[target]
            assert f"IF ((x - x) = {t}#0.0) AND ((p_r - p_r) = {t}#0.0)" in text, path
            assert "ABS(x) <=" not in text, path


def test_the_finiteness_test_is_false_for_nan_and_both_infinities_in_both_types():
    for cast in (np.float32, np.float64):
        with np.errstate(invalid="ignore"):
            for value, finite in ((np.nan, False), (np.inf, False), (-np.inf, False),
                                  (np.finfo(cast).max, True), (-np.finfo(cast).max, True),
                                  (np.finfo(cast).smallest_subnormal, True), (0.0, True)):
                v = cast(value)
                assert bool((v - v) == cast(0.0)) is finite, (cast, value)


@pytest.mark.parametrize("target", ["st-real"])  # REAL's bench has the looser tolerances
def test_a_mutated_block_fails_the_executor_check_and_its_test_bench(target):
    source = _source(target, "sta_observer.st")
    mutant = EstimatorBlock(Library().load(_mutated(source))[0], TARGETS[target])
    ref = reference("sta", "trapezoid")
    states = {n: v[:, 0] for n, v in ref.states.items()}
    out, _ = mutant.one_step(states, paper_scenario("trapezoid").inputs())
    expected = ref.outputs["force"][:, 0]
    assert np.max(np.abs(out["force"] - expected)) > 100.0  # N, far beyond either bound
    final = run_testbench(_mutated(source), _source(target, "sta_observer_testbench.st"))
    assert final["done"] and not final["passed"] and final["first_failure"] >= 1


def test_sources_that_differ_in_real_values_share_one_parse_and_keep_their_values():
    """A mutant (one constant changed), the same block in LREAL, and the block wrapped and
    commented otherwise are not parsed again: blark's tree of the one canonical template is
    copied and gets each source's values and real type back, so that it is the tree blark
    makes of that source (whose comments and positions the executor does not read)."""
    from blark import parse_source_code

    from firmware_sim.runners import st_executor

    source = _source("st-real", "sta_observer.st")
    original_items, _ = st_executor.parse(source)
    parses = st_executor._parse_template.cache_info().misses
    for other in (_mutated(source, "viscous"),
                  _mutated(_source("st-lreal", "sta_observer.st"), "viscous")):
        items, _ = st_executor.parse(other)
        assert st_executor._parse_template.cache_info().misses == parses
        direct = parse_source_code(other, parser=st_executor._parser()).transform().items
        assert repr(items) == repr(direct)
        assert repr(items) != repr(original_items)
    rewrapped = source.replace(" := ", " :=\n        (* wrapped *) ").replace("    ", "\t")
    assert repr(st_executor.parse(rewrapped)[0]) == repr(original_items)
    assert st_executor._parse_template.cache_info().misses == parses
    assert repr(st_executor.parse(source)[0]) == repr(original_items)


def test_the_executor_refuses_what_the_printer_never_emits():
    base = "FUNCTION_BLOCK f\nVAR_INPUT a : LREAL; END_VAR\nVAR_OUTPUT y : {t}; END_VAR\n{s}\n" \
           "END_FUNCTION_BLOCK\n"
    for statement, t, message in [("y := SIN(a);", "LREAL", "SIN"),
                                  ("y := a;", "REAL", "assignment of LREAL to REAL"),
                                  ("y := a + 1;", "LREAL", "mixed types"),
                                  ("WHILE a > LREAL#0.0 DO y := a; END_WHILE;", "LREAL",
                                   "WhileStatement")]:
        with pytest.raises(StError, match=message):
            Library().load(base.format(t=t, s=statement))
    (unit,) = Library().load(base.format(t="LREAL", s="y := LN(a);"))
    instance = unit.instance()
    with pytest.raises(StError, match=r"LN of 0\.0"):
        unit.run(instance)  # a = 0: what some PLCs fault on


def test_non_finite_inputs_skip_the_step_as_in_c():
    lib = block("st-real", "sta")
    data = paper_scenario("trapezoid").inputs()
    inputs = {n: v[:400].copy() for n, v in data.items()}
    inputs["p_r"][200:210] = np.nan
    inputs["x"][300] = np.inf
    out = lib.run(inputs)
    bad = ~np.isfinite(inputs["p_r"]) | ~np.isfinite(inputs["x"])
    assert np.all(out["status"][bad] == 4)
    for field in OUTPUTS:
        held = out[field][np.flatnonzero(bad)]
        before = out[field][np.flatnonzero(bad) - 1]
        assert np.all((held == before) | bad[np.flatnonzero(bad) - 1])
    ref = run_reference(model("sta"), {n: v.astype(np.float32).astype(np.float64)
                                       for n, v in inputs.items()})
    np.testing.assert_array_equal(out["status"], ref.status[:, 0])


def test_reset_initialises_again_from_the_current_inputs():
    lib = block("st-lreal", "hosm")
    data = paper_scenario("trapezoid").inputs()
    instance = lib.instance()
    for k in range(500):
        for n, v in data.items():
            instance[n] = float(v[k])
        lib.unit.run(instance)
    instance["reset"] = True
    lib.unit.run(instance)
    fresh = lib.instance()
    for n in data:
        fresh[n] = instance[n]
    lib.unit.run(fresh)
    for name in (*OUTPUTS, *lib.states):
        assert instance[name] == fresh[name], name


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_plcopen_xml_is_well_formed_and_declares_the_interface(target, estimator):
    name = ESTIMATOR_NAMES[estimator]
    root = etree.parse(str(GENERATED / target / f"{name}.xml")).getroot()
    assert root.tag == f"{TC6}project"
    for child in ("fileHeader", "contentHeader", "types", "instances"):
        assert root.find(f"{TC6}{child}") is not None, child
    pous = {p.get("name"): p for p in root.iter(f"{TC6}pou")}
    assert {n: p.get("pouType") for n, p in pous.items()} == {
        name: "functionBlock", f"{name}_testbench": "program"}
    unit = block(target, estimator).unit
    interface = pous[name].find(f"{TC6}interface")
    lists = {"inputVars": "input", "outputVars": "output", "tempVars": "temp"}
    for xml_list, section in lists.items():
        declared = {v.get("name").lower(): next(iter(v.find(f"{TC6}type"))).tag[len(TC6):]
                    for v in interface.find(f"{TC6}{xml_list}")}
        assert declared == {n: v.type for n, v in unit.variables.items()
                            if v.section == section}, xml_list
    body = pous[name].find(f"{TC6}body/{TC6}ST")
    text = "".join(body.itertext())
    st_text = _source(target, f"{name}.st")
    assert text.strip() in st_text  # the same body as the .st file
    bench = pous[f"{name}_testbench"].find(f"{TC6}interface")
    arrays = [v for v in bench.iter(f"{TC6}variable") if v.find(f"{TC6}type/{TC6}array")
              is not None]
    assert len(arrays) == 8
    for array in arrays:
        assert len(array.findall(f"{TC6}initialValue/{TC6}arrayValue/{TC6}value")) \
            == TESTBENCH_SAMPLES


@pytest.fixture(scope="module")
def custom_st(tmp_path_factory, config):
    out = tmp_path_factory.mktemp("custom_st")
    generate(config, out, ["st-lreal"], "all", friction=LAW, st_bench=st_bench_scenario(config))
    return out / "st-lreal"


@pytest.mark.slow  # two more blocks for blark to parse (2-3 s each)
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_a_users_friction_law_prints_and_executes(custom_st, config, estimator):
    """tanh has no ST function: it prints as sign(a) (1 - EXP(-2|a|)) / (1 + EXP(-2|a|))."""
    name = ESTIMATOR_NAMES[estimator]
    text = (custom_st / f"{name}.st").read_text()
    assert "fr_z" not in text and "EXP(" in text
    motion = MoveAndHold(positions=(0.05, 0.15), move_time=0.9, hold_time=0.35)
    scenario = simulate(config, "custom", motion, trapezoid_load, duration=2.0, seed=5,
                        friction=LAW)
    builder = BUILDERS[estimator]
    ref = run_reference(builder(config, friction=LAW), scenario.inputs(), record_states=True)
    lib = load_block(str(custom_st / f"{name}.st"), "LREAL")
    out, _ = lib.one_step({k: v[:, 0] for k, v in ref.states.items()}, scenario.inputs())
    for field in OUTPUTS:
        expected = ref.outputs[field][:, 0]
        assert np.max(np.abs(out[field] - expected)) <= 1e-12 * max(np.max(np.abs(expected)),
                                                                     1)


def test_a_function_st_cannot_express_is_refused_naming_it(config, tmp_path):
    from codegen.errors import UserError
    from codegen.model.friction import StaticFriction, v

    law = StaticFriction(300.0 * sp.atan(v / 0.001))
    with pytest.raises(UserError, match="cannot express atan"):
        generate(config, tmp_path, ["st-real"], "sta", friction=law,
                 st_bench=st_bench_scenario(config))
    assert not any(tmp_path.iterdir())


@pytest.mark.slow  # generates, parses and compiles (about 10 s)
def test_simulate_runs_the_st_through_the_executor(tmp_path):
    import csv
    import shutil
    import subprocess

    command = shutil.which("smo-codegen")
    assert command, "the console script `smo-codegen` is not installed (pip install -e .)"
    result = subprocess.run([command, "simulate", "--duration", "1", "--target", "float64",
                             "st-lreal", "st-real", "--out", "o"], cwd=tmp_path,
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    with open(tmp_path / "o" / "metrics.csv") as handle:
        rows = {(r["target"], r["quantity"]): float(r["rms"]) for r in csv.DictReader(handle)}
    assert rows[("st-lreal", "force_error")] == pytest.approx(rows[("float64", "force_error")],
                                                              rel=1e-9)
    assert rows[("st-real", "force_error")] < 2 * rows[("float64", "force_error")]


@pytest.mark.parametrize(("plant", "scenario", "variant"), [
    pytest.param("heavy", "rate_1kHz", "hosm3", marks=pytest.mark.slow),  # 5-7 s each
    pytest.param("paper", "velocity_edge", "hosm5", marks=pytest.mark.slow),
    ("heavy", "heavy_loads", "sta")])
def test_beyond_the_paper_rig(tmp_path, plant, scenario, variant):
    """Other plants, rates and orders (HOSM N = 3 and 5 print their cube and fifth roots as
    guarded EXP(LN(.) / n)): LREAL one step within 1e-12, REAL closed loop within 1 % (+1 N)
    of float64 against the truth."""
    from codegen.bench.envelope_check import VARIANTS, envelope_scenario
    from firmware_sim.world.envelope_scenarios import ENVELOPE_SCENARIOS, PLANTS, envelope_config

    case = ENVELOPE_SCENARIOS[scenario]
    config = envelope_config(PLANTS[plant], case.config, VARIANTS[variant], source=plant)
    estimator = "sta" if variant == "sta" else "hosm"
    generate(config, tmp_path, list(TARGETS), estimator, st_bench=st_bench_scenario(config))
    data = envelope_scenario(plant, scenario, min(case.duration, 2.0))
    builder = BUILDERS[estimator]
    ref = run_reference(builder(config), data.inputs(), record_states=True)
    name = ESTIMATOR_NAMES[estimator]
    lreal = load_block(str(tmp_path / "st-lreal" / f"{name}.st"), "LREAL")
    out, _ = lreal.one_step({k: v[:, 0] for k, v in ref.states.items()}, data.inputs())
    for field in OUTPUTS:
        expected = ref.outputs[field][:, 0]
        assert np.max(np.abs(out[field] - expected)) <= 1e-12 * max(np.max(np.abs(expected)),
                                                                     1), field
    real = load_block(str(tmp_path / "st-real" / f"{name}.st"), "REAL").run(data.inputs())
    truth = data.truth["F"]
    err_real = np.sqrt(np.mean((real["force"] - truth) ** 2))
    err_ref = np.sqrt(np.mean((ref.outputs["force"][:, 0] - truth) ** 2))
    assert within_reference(err_real, err_ref), (err_real, err_ref)


def test_readme_figures_are_the_generated_blocks():
    """Lines and variables in docs/plc.md's table are those of the committed blocks."""
    from codegen.bench.st_figures import SECTIONS, figures
    from tests.conftest import ROOT

    readme = (ROOT / "docs" / "plc.md").read_text()
    for row in figures(GENERATED, duration=0.5):
        cells = [str(row["lines"]), *(str(row[s]) for s in SECTIONS)]
        line = f"| {row['target']} | `{row['block']}` | {' | '.join(cells)} |"
        assert line in readme, line


def test_a_comment_cannot_close_itself():
    """A meaning or preamble text with `*)` in it would end the ST comment early."""
    from codegen.quoting import st_comment
    from codegen.targets.st.backend import StVariable

    assert st_comment("s*(x) (*note*)") == "s*(x) ( *note* )"
    assert StVariable("v", "REAL", "a *) b").comment == "a * ) b"
