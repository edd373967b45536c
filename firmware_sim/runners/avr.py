"""A core whose int has 16 bits: the AVR ATmega2560 with Debian's gcc-avr and avr-libc, run on
simavr. The q31 code must not compute in int what needs 32 bits (a constant above 32767
without a 32-bit type, a 1 << n with n >= 15, a promotion that the code relies on)."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np

from firmware_sim.runners.bare_metal import (
    Firmware,
    Report,
    absent_tools,
    build_program,
    decode_report,
)
from firmware_sim.runners.harness import CompiledEstimator

SOURCES = Path(__file__).with_name("avr")
PACKAGES = ("gcc-avr", "avr-libc", "simavr")
COMPILER = "avr-gcc"
MCU = "atmega2560"
FLAGS = (f"-mmcu={MCU}",)
AVR_LIBC_HEADER = Path("/usr/lib/avr/include/avr/io.h")
EMULATOR = ("simavr", "-m", MCU, "-f", "16000000")
EMULATOR_TIMEOUT = 300.0  # seconds
# simavr prints each line the USART sent to stderr, coloured, its newline shown as "."
USART_LINE = re.compile(r"\x1b\[32m(.*)\.$", re.M)


def missing_tools() -> str | None:
    """None when avr-gcc, avr-libc and simavr are here, else what to do about it."""
    return absent_tools((COMPILER, "simavr"), {"avr-libc": AVR_LIBC_HEADER}, PACKAGES)


def build_firmware(generated: Path, lib: CompiledEstimator, inputs: dict[str, np.ndarray],
                   steps: int, report: bool) -> Firmware:
    """The test program with avr/board.c and avr-libc's startup, the table in program
    memory, the stack between the end of .bss (__heap_start) and RAMEND (__stack)."""
    build_dir, objects = build_program(
        generated, lib, inputs, steps, report, tag="avr", compiler=COMPILER, flags=FLAGS,
        own=SOURCES, link_flags=["-Wl,--gc-sections", "-Wl,--defsym=__stack_limit=__heap_start",
                                 "-Wl,--defsym=__stack_top=__stack"])
    return Firmware(build_dir / "firmware.elf", f"AVR {MCU}", EMULATOR, "avr-", build_dir,
                    steps, report, objects)


def run_report(firmware: Firmware, lib: CompiledEstimator) -> Report:
    """Run a REPORT build on simavr and decode what it reports."""
    try:
        done = subprocess.run([*firmware.emulator, str(firmware.elf)], capture_output=True,
                              text=True, check=False, timeout=EMULATOR_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"{firmware.elf} on simavr did not finish in "
                           f"{EMULATOR_TIMEOUT:g} s") from None
    if done.returncode != 0:
        raise RuntimeError(f"{firmware.elf} on simavr failed (exit {done.returncode}):\n"
                           f"{done.stderr[-2000:]}")
    return decode_report(firmware, lib, "\n".join(USART_LINE.findall(done.stderr)))
