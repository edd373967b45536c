"""Hostile inputs to [sensors], [accuracy] and duty cycles: each is one line and exit 2."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from codegen.cli.smo_codegen import main
from codegen.config import UserError, config_from_dict

PRESS = Path(__file__).resolve().parent.parent / "examples" / "press"


@pytest.mark.parametrize(("key", "value", "allowed"), [
    ("x_noise", -1e-6, "allowed: 0 or 1e-12 to 1 m"),
    ("p_noise", -5.0, "allowed: 0 or 1e-06 to 1e+09 Pa"),
])
def test_a_negative_noise_is_refused(key, value, allowed):
    """A noise is an RMS: the simulated sensor's normal draw would raise on a negative one."""
    message = re.escape(f"sensors.{key} = {value} must be >= 0; {allowed}") + "$"
    with pytest.raises(UserError, match=message):
        config_from_dict({"sensors": {key: value}})


def test_the_refusal_says_the_magnitudes_without_markdown_escapes():
    with pytest.raises(UserError) as caught:
        config_from_dict({"friction": {"sigma": 1e12}})
    assert "0 or |value| 1e-06 to 1e+08" in str(caught.value)
    assert "\\" not in str(caught.value)


def test_a_nonpositive_resolution_says_what_is_allowed():
    with pytest.raises(UserError, match=r"x_resolution = 0 must be > 0; allowed: 1e-09 to 1 m$"):
        config_from_dict({"sensors": {"x_resolution": 0}})


def test_a_negative_noise_on_the_command_line_is_one_line_and_exit_2(tmp_path, capsys):
    config = tmp_path / "m.toml"
    config.write_text((PRESS / "machine.toml").read_text().replace(
        "x_noise = 1.9e-6", "x_noise = -1.9e-6"))
    status = main(["simulate", "--config", str(config),
                   "--duty-cycle", str(PRESS / "duty_cycle.toml")])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and "sensors.x_noise = -1.9e-06 must be >= 0" in err


def _duty(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "cycle.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(("segment", "message"), [
    ("move = 0.1\nv_max = 0.25\na_max = 5e-324",
     "segment 1: move = 0.1 m at a_max = 4.94066e-324 m/s^2 never reaches a speed; "
     "allowed: a move that lasts at most 3600 s"),
    ("hold = 1.0\nload = {t = [], F = []}",
     "segment 1.load: t and F must be lists of the same length, at least one point"),
])
def test_a_degenerate_segment_is_one_refusal(tmp_path, segment, message):
    """A subnormal a_max underflows the peak speed to 0 (a division by zero before)."""
    from codegen.records.duty_cycle import load_duty_cycle
    config = config_from_dict({})
    with pytest.raises(UserError, match=re.escape(message)):
        load_duty_cycle(_duty(tmp_path, f"start = 0.05\n[[segment]]\n{segment}\n"), config)


def test_ctrl_c_while_the_command_imports_is_one_line_and_130(monkeypatch, capsys):
    """SIGINT in the first seconds lands in the import of the command's module (SymPy,
    SciPy), before the command runs: it was a KeyboardInterrupt traceback."""
    import importlib

    def interrupted(name: str):
        raise KeyboardInterrupt

    monkeypatch.setattr(importlib, "import_module", interrupted)
    status = main(["tune", "--config", str(PRESS / "machine.toml")])
    err = capsys.readouterr().err
    assert status == 130
    assert err == "smo-codegen tune: interrupted by SIGINT before it started; nothing was written\n"


def test_tune_write_to_a_symlink_of_the_config_names_the_link(tmp_path, capsys):
    """The link points at a regular file: "not a regular file" misled. Refused before the
    design is searched, the link and its file unchanged."""
    config = tmp_path / "machine.toml"
    text = (PRESS / "machine.toml").read_text()
    config.write_text(text)
    link = tmp_path / "link.toml"
    link.symlink_to(config.name)
    status = main(["tune", "--config", str(config), "--write", str(link)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1
    assert f"cannot write {link}: it is a symbolic link (to machine.toml)" in err
    assert link.is_symlink() and config.read_text() == text


def test_a_segment_with_move_and_hold_says_it_is_one_or_the_other(tmp_path):
    from codegen.config import load_config
    from codegen.errors import UserError
    from codegen.records.duty_cycle import load_duty_cycle

    path = tmp_path / "both.toml"
    path.write_text("start = 0.1\n[[segment]]\nmove = 0.1\nhold = 1.0\nv_max = 0.1\n"
                    "a_max = 1.0\n")
    with pytest.raises(UserError, match=r"either a move .* or a hold"):
        load_duty_cycle(path, load_config())
