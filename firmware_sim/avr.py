"""A core whose int has 16 bits: the AVR ATmega2560 with Debian's gcc-avr and avr-libc. The
q31 code must not compute in int what needs 32 bits (a constant above 32767 without a
32-bit type, a 1 << n with n >= 15, a promotion that the code relies on)."""

from __future__ import annotations

import shutil
from pathlib import Path

PACKAGES = ("gcc-avr", "avr-libc")
COMPILER = "avr-gcc"
FLAGS = ("-mmcu=atmega2560",)
INSTALL_HINT = "apt-get update && apt-get install -y " + " ".join(PACKAGES)


def missing_tools() -> str | None:
    """None when avr-gcc and avr-libc are here, else what to do about it."""
    absent = [] if shutil.which(COMPILER) else [COMPILER]
    if not Path("/usr/lib/avr/include/avr/io.h").exists():
        absent.append("avr-libc")
    if not absent:
        return None
    return f"{', '.join(absent)} not found; install them with: {INSTALL_HINT}"
