"""`smo-codegen tune` designing for a machine of our own (the 80 kg press of examples/press,
1 kHz, with 12- and 16-bit stroke sensors): the design it writes from one duty cycle is at
least as good as the configuration it read on a second, different duty cycle; it never
reports a design worse than the one it read; --write gives a whole configuration; the
envelope's L without data; and the refusals of issue 25 (a short recording, another file)."""

from __future__ import annotations

import contextlib
import io
import json
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest
import tomli_w

from codegen.cli.smo_codegen import main
from codegen.config import load_config
from codegen.design.score import force_score, objective
from codegen.model.estimators import BUILDERS
from codegen.records.duty_cycle import load_duty_cycle
from codegen.records.recording import save_csv
from codegen.reference import run_reference
from firmware_sim.world.plant import simulate_duty_cycle

PRESS = Path(__file__).resolve().parents[2] / "examples" / "press" / "machine.toml"

#: The job tune designs on: two strokes of a press to 30 kN with a one-second hold.
TUNED_ON = """start = 0.05
repeat = 2

[[segment]]
move = 0.25
v_max = 0.25
a_max = 2.5
load = 1500.0

[[segment]]
move = 0.02
v_max = 0.01
a_max = 0.5
load = [1500.0, 30000.0]

[[segment]]
hold = 1.0
load = 30000.0

[[segment]]
hold = 0.3
load = [30000.0, 1500.0]

[[segment]]
move = -0.27
v_max = 0.3
a_max = 3.0
load = 1500.0

[[segment]]
hold = 0.5
load = 1500.0
"""

#: The job the design is judged on, which tune never saw: shorter and slower strokes from
#: another place, a lower force that changes during a longer hold, and a long pause.
JUDGED_ON = """start = 0.30
repeat = 2

[[segment]]
move = 0.10
v_max = 0.12
a_max = 1.5
load = 800.0

[[segment]]
move = 0.01
v_max = 0.02
a_max = 1.0
load = [800.0, 18000.0]

[[segment]]
hold = 1.5
load = {t = [0.0, 0.7, 1.5], F = [18000.0, 24000.0, 21000.0]}

[[segment]]
hold = 0.3
load = [21000.0, 800.0]

[[segment]]
move = -0.11
v_max = 0.2
a_max = 2.0
load = 800.0

[[segment]]
hold = 1.5
load = 800.0
"""



def _press(tmp_path: Path, bits: int) -> Path:
    """The press of examples/press with a `bits`-bit stroke sensor over its 0.5 m stroke and
    an RMS noise of a quarter step."""
    raw = tomllib.loads(PRESS.read_text())
    step = 0.5 / 2**bits
    raw["sensors"].update(x_resolution=step, x_noise=step / 4)
    path = tmp_path / f"press{bits}.toml"
    path.write_text(tomli_w.dumps(raw))
    return path


def _scores_on(config_path: Path, duty_path: Path) -> dict[str, float]:
    """Each estimator's objective on the duty cycle, run on the configured machine."""
    config = load_config(config_path)
    data = simulate_duty_cycle(config, load_duty_cycle(duty_path, config))
    out = {}
    for name, build in BUILDERS.items():
        force = run_reference(build(config), data.inputs()).outputs["force"][:, 0]
        out[name] = objective(force_score(force, data), config.accuracy)
    return out


def _run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["tune", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@dataclass(frozen=True)
class Tuned:
    """One `tune --duty-cycle TUNED_ON --write --json` of the press with a `bits`-bit
    stroke sensor: its input, the file it wrote and what it printed."""

    config: Path
    duty_cycle: Path
    written: Path
    code: int
    out: str
    err: str


@pytest.fixture(scope="module")
def tuned_press(tmp_path_factory) -> Callable[[int], Tuned]:
    """The first design of each sensor, made once for the tests of this file that start
    from it (a design search over the press's duty cycle is the slowest part of these tests)."""
    runs: dict[int, Tuned] = {}

    def tuned(bits: int) -> Tuned:
        if bits not in runs:
            folder = tmp_path_factory.mktemp(f"press{bits}")
            config, tuned_on = _press(folder, bits), folder / "job_a.toml"
            tuned_on.write_text(TUNED_ON)
            written = folder / "tuned.toml"
            capture = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(capture[0]), contextlib.redirect_stderr(capture[1]):
                code = main(["tune", "--config", str(config), "--duty-cycle", str(tuned_on),
                             "--write", str(written), "--json"])
            runs[bits] = Tuned(config, tuned_on, written, code, capture[0].getvalue(),
                               capture[1].getvalue())
        return runs[bits]
    return tuned


@pytest.mark.parametrize("bits", [12, 16])
def test_the_design_holds_on_a_duty_cycle_it_was_not_tuned_on(bits, tmp_path, tuned_press):
    run = tuned_press(bits)
    judged_on = tmp_path / "job_b.toml"
    judged_on.write_text(JUDGED_ON)
    config, written, code, out, err = run.config, run.written, run.code, run.out, run.err
    assert code == 0, err
    assert "Traceback" not in err and "\r" not in err  # no bar when stderr is no terminal
    search = json.loads(out)["search"]
    for estimator in BUILDERS:  # never worse on the data it designed on
        assert search["after"][estimator]["rms"] <= search["before"][estimator]["rms"]
    before, after = _scores_on(config, judged_on), _scores_on(written, judged_on)
    for estimator in BUILDERS:
        assert after[estimator] <= before[estimator], (estimator, before, after)


def test_the_design_scored_is_the_design_written(tmp_path, capsys, tuned_press):
    """What tune reports after its search is the written file's own score: tuned again on
    the same data, the file's "before" is the first run's "after", figure for figure, and
    the second run is no worse."""
    run = tuned_press(16)
    assert run.code == 0, run.err
    reported = json.loads(run.out)["search"]["after"]
    second = tmp_path / "second.toml"
    code, out, err = _run(capsys, "--config", str(run.written), "--duty-cycle",
                          str(run.duty_cycle), "--write", str(second), "--json")
    assert code == 0, err
    search = json.loads(out)["search"]
    for estimator in BUILDERS:
        assert search["before"][estimator] == pytest.approx(reported[estimator], rel=1e-12)
        assert search["after"][estimator]["rms"] <= search["before"][estimator]["rms"]


def test_write_to_a_new_file_is_the_input_with_the_tuned_keys(tmp_path, capsys, monkeypatch):
    """The new file generates exactly what the input does once the tuned keys (as --json
    reports them) are set in it by hand: nothing of the machine is lost."""
    tuned, by_hand = tmp_path / "tuned", tmp_path / "by_hand"
    tuned.mkdir()
    by_hand.mkdir()
    code, out, err = _run(capsys, "--config", str(PRESS), "--write",
                          str(tuned / "machine.toml"), "--json")
    assert code == 0, err
    r = json.loads(out)
    raw = tomllib.loads(PRESS.read_text())
    raw.setdefault("sta", {}).update(L=r["sta"]["L"], k1=r["sta"]["k1"], k2=r["sta"]["k2"])
    raw.setdefault("hosm", {}).update(L=r["hosm"]["L"], gains=r["hosm"][r["hosm"]["written"]])
    raw.setdefault("filter", {}).update(numerator=r["filter"]["numerator"],
                                        denominator=r["filter"]["denominator"])
    (by_hand / "machine.toml").write_text(tomli_w.dumps(raw))
    outputs = {}
    for folder in (tuned, by_hand):
        monkeypatch.chdir(folder)
        assert main(["generate", "--config", "machine.toml", "--target", "float64",
                     "--out", "out"]) == 0
        assert main(["generate", "--config", "machine.toml", "--target", "q31",
                     "--out", "out"]) == 0
        outputs[folder] = {p.relative_to(folder): p.read_bytes()
                           for p in sorted((folder / "out").rglob("*")) if p.is_file()}
    assert outputs[tuned] == outputs[by_hand] and len(outputs[tuned]) >= 4
    written = tomllib.loads((tuned / "machine.toml").read_text())
    assert written["plant"] == raw["plant"] and written["sensors"] == raw["sensors"]


def test_without_data_L_comes_from_the_envelope(tmp_path, capsys):
    """STA's L is the declared acceleration bound; HOSM's the N-th derivative the envelope
    implies, the (N-1)-th over the actuator's time constant mu (eqs. 19-22)."""
    code, out, err = _run(capsys, "--config", str(PRESS), "--json")
    assert code == 0, err
    r = json.loads(out)
    config = load_config(PRESS)
    assert r["sta"]["L"] == 3.0  # ranges.a = [-3, 3]
    assert r["sta"]["k2"] == pytest.approx(1.1 * 3.0)
    mu = r["actuator"]["mu"]
    highest = config.ranges.derivatives[-1]
    assert r["hosm"]["L"] == pytest.approx(highest / mu)
    act = r["actuator"]  # the valve's and the oil column's time constants, the slower
    assert mu == pytest.approx(max(1 / (config.actuator.zeta_v * config.actuator.omega_v),
                                   1 / (act["zeta_h"] * act["omega_h"])))


def test_an_L_below_the_envelope_is_warned_with_its_cost(tmp_path, capsys):
    config = tmp_path / "low.toml"
    config.write_text("[plant]\nm = 50.0\n\n[sta]\nL = 2.0\n\n[ranges]\na = [-10.0, 10.0]\n")
    code, _, err = _run(capsys, "--config", str(config))
    assert code == 0
    line = next(x for x in err.splitlines() if "sta.k2" in x)
    # m (|a| - k2) = 50 (10 - 2.2)
    assert "390 N" in line and "ranges.a" in line


def test_write_into_another_configuration_is_refused(tmp_path, capsys):
    """A design for the configuration read never lands in another machine's file."""
    other = tmp_path / "mine.toml"
    text = "[plant]\nm = 50.0\nA = 0.005\n\n[sta]\nL = 40.0\n"
    other.write_text(text)
    code, _, err = _run(capsys, "--write", str(other))
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "--config" in err
    assert other.read_text() == text
    code, _, err = _run(capsys, "--config", str(other), "--write", str(other))
    assert code == 0, err
    assert load_config(other).plant.m == 50.0 and load_config(other).sta.L != 40.0


def test_a_file_that_is_not_a_configuration_is_refused(tmp_path, capsys):
    notes = tmp_path / "notes.toml"
    notes.write_text("title = 'my notes'\n")
    code, _, err = _run(capsys, "--write", str(notes))
    assert code == 2 and "not a configuration" in err
    assert notes.read_text() == "title = 'my notes'\n"


def test_a_recording_too_short_to_score_is_refused(tmp_path, capsys):
    config = load_config(PRESS)
    duty = tmp_path / "job.toml"
    duty.write_text(TUNED_ON)
    data = simulate_duty_cycle(config, load_duty_cycle(duty, config))
    short = tmp_path / "short.csv"
    keep = 2
    save_csv(type(data)(data.name, data.t[:keep], data.x[:keep], data.p_r[:keep],
                        data.p_l[:keep], {k: v[:keep] for k, v in data.truth.items()}), short)
    code, out, err = _run(capsys, "--config", str(PRESS), "--recording", str(short),
                          "--write", str(tmp_path / "new.toml"))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and "at least" in err
    assert not (tmp_path / "new.toml").exists()
