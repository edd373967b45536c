"""The q31 target beyond ARM. On an RV32IMC core (gcc-riscv64-unknown-elf with picolibc, on
QEMU's virt machine) every output of every sample equals the host build and the Python
integer model, as on the Cortex-M cores. For a core whose int has 16 bits (AVR, avr-gcc with
avr-libc) every generated file compiles with the strict warning set and -Werror: a constant
or a shift that needs 32 bits but is computed in int would be a bug there.

CI installs the tools (.ci/run) and sets SMO_REQUIRE_EMBEDDED=1, so that missing tools fail
there; elsewhere the tests install them when running as root, or skip saying how."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from firmware_sim import avr, riscv
from firmware_sim.harness import STRICT_WARNINGS
from tests.conftest import require_debian_tools
from tests.test_cortex_m import Q31_KEYS, _q31_case, assert_q31_bit_exact


@pytest.mark.parametrize("key", Q31_KEYS)
def test_q31_is_bit_exact_on_rv32imc(key):
    require_debian_tools(riscv.missing_tools, riscv.PACKAGES)
    directory, lib, _, words = _q31_case(key)
    assert_q31_bit_exact(riscv.build_firmware(Path(directory), lib, words, len(words["x"]),
                                              report=True), key)


@pytest.mark.parametrize("key", Q31_KEYS)
def test_q31_compiles_warning_free_with_a_16_bit_int(key, tmp_path):
    require_debian_tools(avr.missing_tools, avr.PACKAGES)
    directory = Path(_q31_case(key)[0])
    for source in sorted(directory.glob("*.c")):
        done = subprocess.run([avr.COMPILER, *avr.FLAGS, "-std=c99", "-O2", *STRICT_WARNINGS,
                               "-c", str(source), "-o", str(tmp_path / f"{source.stem}.o")],
                              capture_output=True, text=True, check=False)
        assert done.returncode == 0, done.stderr
