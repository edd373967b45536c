"""The values each generated C estimator computes, pinned: what the generated code prints may
change (layout, comments, names, headers), what it computes may not. The digests are of the
closed-loop outputs on two paper scenarios and of one step from every reference state
(outputs and next states), as raw bytes; a change in one bit of one word changes them.

The float64 target calls the C library's exp, log and pow; its digests are those of glibc's
libm on x86-64 (float32 computes exp and log itself, and q31 is integer arithmetic).
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from tests.conftest import compiled, paper_scenario, reference

SCENARIOS = ("trapezoid", "saw")

#: sha256 of `_values(target, estimator)`, recorded from the generated/ of main before the
#: targets moved into codegen/targets/ and the printing changed.
DIGESTS = {
    "float64/sta": "2bf2e27710d020346304f93eed82938674eac8277a27b3925218b93187fda377",
    "float64/hosm": "2392067d207ddb4154aa2631f2423c1fbca4480450afa8b21fdfae39f0675422",
    "float32/sta": "027e7e8efd9c59d0bd6e838ef71618ac1345b98764d9646dda3fd44c45a6a7cf",
    "float32/hosm": "d85da0e782ce59246cc186800fba6287bbca09c28b376410312eaf15b05642b3",
    "q31/sta": "aa586257cf958196189ba2dc1edc73deaac85ed4d066d1b702879b7c2bb99070",
    "q31/hosm": "6b86c1232ee575c01a27a46a26543da817ce6cd1ad3750472f32fb3822e9126d",
}


def _digest(columns: dict[str, np.ndarray], into: hashlib._Hash) -> None:
    for field in sorted(columns):
        into.update(field.encode())
        into.update(np.ascontiguousarray(columns[field]).tobytes())


def _values(target: str, estimator: str) -> str:
    digest = hashlib.sha256()
    estimator_c = compiled(target, estimator)
    for scenario in SCENARIOS:
        inputs = paper_scenario(scenario).inputs()
        if target == "q31":
            inputs = estimator_c.quantize(inputs)
        _digest(estimator_c.run(inputs), digest)
        if target != "q31":
            ref = reference(estimator, scenario)
            states = {name: values[:, 0] for name, values in ref.states.items()}
            out, after = estimator_c.one_step(states, inputs)
            _digest(out, digest)
            _digest(after, digest)
    return digest.hexdigest()


@pytest.mark.parametrize("target", ["float64", "float32", "q31"])
@pytest.mark.parametrize("estimator", ["sta", "hosm"])
def test_generated_code_computes_the_pinned_values(target, estimator):
    assert _values(target, estimator) == DIGESTS[f"{target}/{estimator}"]


if __name__ == "__main__":
    for t in ("float64", "float32", "q31"):
        for e in ("sta", "hosm"):
            print(f'    "{t}/{e}": "{_values(t, e)}",')
