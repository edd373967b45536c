"""What the float targets refuse of the configuration because their number type cannot
compute it well enough: a stroke declared far from 0, a filter whose coefficients lose their
DC gain; and what they still accept at the edges."""

from __future__ import annotations

import pytest

from codegen.cli.generate import main as generate
from tests.cli.helpers import in_process

CASES = {
    # (configuration, target, refused, fragments of the message)
    "stroke at 6 m, float32": ("[ranges]\nx = [6.0, 6.25]\n", "float32", True,
                               ["ranges.x = [6, 6.25]", "2^21", "allowed:"]),
    "stroke at 100 m, float32": ("[ranges]\nx = [100.0, 100.25]\n", "float32", True,
                                 ["float32 spaces its numbers"]),
    "stroke at 1 m, float32": ("[ranges]\nx = [1.0, 1.25]\n", "float32", False, []),
    "stroke at 100 m, float64": ("[ranges]\nx = [100.0, 100.25]\n", "float64", False, []),
    "5 kHz, float32": ("[sampling]\nfs = 5000\n", "float32", False, []),
    "10 kHz, float32": ("[sampling]\nfs = 10000\n", "float32", False, []),
    "20 kHz, float32": ("[sampling]\nfs = 20000\n", "float32", True, ["DC gain 1.0022", "0.001"]),
    # the PLC's REAL is float32 and LREAL float64: the same limits
    "stroke at 6 m, st-real": ("[ranges]\nx = [6.0, 6.25]\n", "st-real", True, ["float32"]),
    "stroke at 6 m, st-lreal": ("[ranges]\nx = [6.0, 6.25]\n", "st-lreal", False, []),
    "20 kHz, st-real": ("[sampling]\nfs = 20000\n", "st-real", True, ["DC gain 1.0022"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_float_targets_refuse_what_their_type_cannot_resolve(case, tmp_path):
    toml, target, refused, fragments = CASES[case]
    (tmp_path / "c.toml").write_text(toml)
    done = in_process(["--target", target, "--config", "c.toml", "--out", "o"], tmp_path,
                      generate)
    if refused:
        assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert not (tmp_path / "o").exists()
        for fragment in fragments:
            assert fragment in done.stderr, done.stderr
    else:
        assert done.returncode == 0, done.stderr
        suffix = "*.st" if target.startswith("st-") else "*.c"
        assert len(list((tmp_path / "o" / target).glob(suffix))) >= 2
