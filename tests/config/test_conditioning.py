"""The frictional lag's discretisation is refused where it is ill-conditioned, and verified
where it is accepted (issue 25, class 2).

f += (Ts/tau) (target - f) has its pole at 1 - Ts/tau: for Ts > tau it is negative, f
overshoots its target every step with alternating sign, and errors pass through it with the
l1 gain (Ts/tau) / (2 - Ts/tau), unbounded at Ts = 2 tau (the float64 reference itself was
9865 N RMS off the truth at tau = 0.00025001). So tau >= Ts is required. Where it is
accepted, a short lag still multiplies the presliding state's rounding by |alpha| / tau
(6000 N per unit of z at tau = Ts with the paper's alpha): verify's float32 tolerance of the
lag follows that, so correct code passes."""

from __future__ import annotations

import pytest

from codegen.config import config_from_dict
from codegen.errors import UserError
from tests.cli.helpers import in_process, one_line_refusal


@pytest.mark.parametrize(("tau", "said"), [
    ("0.0003", ("Ts = 0.0005 s > friction.tau = 0.0003 s", "amplified 5 times",
                "fs >= 1/tau = 3333.33 Hz")),
    ("0.00025001", ("amplified 2.5e+04 times", "fs >= 1/tau = 3999.84 Hz")),
    ("0.0002", ("without bound", "fs >= 1/tau = 5000 Hz")),
    ("0.00025", ("without bound", "fs >= 1/tau = 4000 Hz")),  # Ts = 2 tau exactly
])
def test_a_lag_shorter_than_the_step_is_refused(tmp_path, tau, said):
    (tmp_path / "c.toml").write_text(f"[friction]\ntau = {tau}\n")
    line = one_line_refusal(in_process(["generate", "--target", "float32", "--config",
                                        "c.toml", "--out", "out"], tmp_path))
    for fragment in said:
        assert fragment in line, line
    assert not (tmp_path / "out").exists()


def test_the_bound_is_tau_equal_to_ts():
    """Ts = tau (the lag reaches its target in one step, monotone) is accepted; any shorter
    tau is not."""
    config_from_dict({"friction": {"tau": 0.0005}})
    with pytest.raises(UserError, match=r"friction\.tau"):
        config_from_dict({"friction": {"tau": 0.0005 * (1 - 1e-9)}})


def test_float32_passes_verify_at_the_shortest_lag(tmp_path):
    """tau = Ts: the generated float32 is correct, and verify says so (with a tolerance of
    16 ULP of the lag's scale alone it failed, fr_f 0.0016 N off at sample 237)."""
    (tmp_path / "c.toml").write_text("[friction]\ntau = 0.0005\n")
    made = in_process(["generate", "--target", "float32", "--config", "c.toml", "--out",
                       "out"], tmp_path)
    assert made.returncode == 0, made.stderr
    checked = in_process(["verify", "--target", "float32", "--config", "c.toml",
                          "--generated", "out"], tmp_path)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    assert "state fr_f" in checked.stdout and "|alpha|/tau" in checked.stdout
