"""The q31 force at a constant load (issue 25, class 1): through the command's entry point,
`generate --target q31` either refuses (exit 2, one line, nothing written) or writes code
whose force, after 10^5 steps of a constant input, is within 1 N or 0.1 % of the force
(whichever is larger) of float64's, and within the error bound its header states.

The input is the issue's: x 0.1 m, p_r 20 MPa, p_l 1 MPa, at 1, 20, 50 and 100 kHz, with the
paper's filter (eq. 23), a 1 Hz Butterworth, and HOSM filtering only the inertia with an
order-2 pressure low-pass at 100 rad/s."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from codegen.config import load_config
from codegen.model.estimators import build_models
from codegen.reference import run_reference
from firmware_sim.runners.harness import build
from tests.cli.helpers import in_process, one_line_refusal
from tests.unwrapped import unwrapped

STEPS = 100_000
#: The last steps compared: the transient of the slowest filter here is long over.
TAIL = 1000
WC = 2.0 * math.pi  # 1 Hz
BUTTERWORTH_1HZ = (f"[filter]\nnumerator = [{WC**2!r}]\n"
                   f"denominator = [1.0, {math.sqrt(2.0) * WC!r}, {WC**2!r}]\n")
INERTIA = "[hosm]\nfilter = \"inertia\"\npressure_filter_order = 2\npressure_cutoff = 100.0\n"
CASES = {f"{fs // 1000} kHz, {name}": (fs, text)
         for fs in (1000, 20000, 50000, 100000)
         for name, text in (("eq. 23", ""), ("1 Hz", BUTTERWORTH_1HZ))}
CASES["100 kHz, HOSM inertia"] = (100000, INERTIA)
BOUND = re.compile(r"output force: [^\n]*within ([0-9.e+-]+) N \+ ([0-9.e+-]+) \|F\| of "
                   r"float64")


@pytest.mark.parametrize("case", list(CASES))
def test_the_q31_force_at_a_constant_load_is_float64s_or_refused(tmp_path, case):
    fs, text = CASES[case]
    (tmp_path / "c.toml").write_text(f"[sampling]\nfs = {fs}\n{text}")
    result = in_process(["generate", "--target", "q31", "--config", "c.toml", "--out",
                         "out"], tmp_path)
    if result.returncode != 0:
        line = one_line_refusal(result)
        assert "q31 refused" in line and "allowed" in line, line
        assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]
        return
    config = load_config(tmp_path / "c.toml")
    inputs = {"x": np.full(STEPS, 0.1), "p_r": np.full(STEPS, 20e6),
              "p_l": np.full(STEPS, 1e6)}
    for model in build_models(config, "all"):
        header = unwrapped((tmp_path / "out" / "q31" / f"{model.name}.h").read_text())
        absolute, relative = (float(v) for v in BOUND.search(header).groups())
        compiled = build(tmp_path / "out" / "q31", model.name)
        q31 = compiled.to_float(compiled.run(compiled.quantize(inputs)))["force"][-TAIL:]
        exact = run_reference(model, inputs).outputs["force"][-TAIL:, 0]
        force = float(np.max(np.abs(exact)))
        error = float(np.max(np.abs(q31 - exact)))
        assert error <= max(1.0, 1e-3 * force), (model.name, error, force)
        assert error <= absolute + relative * force, (model.name, error, absolute, relative)
