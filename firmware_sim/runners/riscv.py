"""The bare-metal test program (bare_metal/) on a RISC-V core, a C environment other than the
Cortex-M's: RV32IMC with Debian's gcc-riscv64-unknown-elf and picolibc (its crt0, its
linker script, its semihosted stdio), run on QEMU's `virt` machine by qemu-system-riscv32.
The core has no saturating add and no CLZ (the step calls libgcc's __clzdi2)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from firmware_sim.runners.bare_metal import Firmware, absent_tools, build_program
from firmware_sim.runners.harness import CompiledEstimator

SOURCES = Path(__file__).with_name("riscv")
PACKAGES = ("gcc-riscv64-unknown-elf", "picolibc-riscv64-unknown-elf", "qemu-system-misc")
PICOLIBC_SPECS = Path("/usr/lib/picolibc/riscv64-unknown-elf/picolibc.specs")
CORE = "RV32IMC"
FLAGS = ("-march=rv32imc", "-mabi=ilp32", "--specs=picolibc.specs")
# virt's DRAM starts at 0x80000000: the program in its first 2 MiB, data and stack above
MEMORY = {"__flash": 0x80000000, "__flash_size": 0x200000, "__ram": 0x80200000,
          "__ram_size": 0x200000, "__stack_size": 0x800}
# A plain RV32IMC: no atomics, no floating point, as the code was compiled.
EMULATOR = ("qemu-system-riscv32", "-machine", "virt", "-cpu", "rv32,a=off,f=off,d=off",
            "-bios", "none")


def missing_tools() -> str | None:
    """None when the toolchain, picolibc and the emulator are here, else what to do."""
    return absent_tools(("riscv64-unknown-elf-gcc", "qemu-system-riscv32"),
                        {"picolibc": PICOLIBC_SPECS}, PACKAGES)


def build_firmware(generated: Path, lib: CompiledEstimator, inputs: dict[str, np.ndarray],
                   steps: int, report: bool) -> Firmware:
    """The test program with riscv/board.c, picolibc's semihosting crt0 and its linker
    script, the stack's ends named for bare_metal/stack.c."""
    build_dir, objects = build_program(
        generated, lib, inputs, steps, report, tag="riscv32", compiler="riscv64-unknown-elf-gcc",
        flags=FLAGS, own=SOURCES,
        link_flags=["--oslib=semihost", "--crt0=semihost",
                    *(f"-Wl,--defsym={k}={v:#x}" for k, v in MEMORY.items()),
                    "-Wl,--defsym=__stack_limit=__heap_end", "-Wl,--defsym=__stack_top=__stack"])
    return Firmware(build_dir / "firmware.elf", CORE, EMULATOR, "riscv64-unknown-elf-",
                    build_dir, steps, report, objects)
