"""Build a generated estimator into a bare-metal Cortex-M test program, run it on QEMU, and
measure what a firmware engineer asks: outputs (bit for bit), instructions per step, code and
data size, worst-case stack, and the library routines linked.

Three cores: a Cortex-M4F on QEMU's `mps2-an386` machine, a Cortex-M3 (ARMv7-M without the DSP
extension: no QADD/QSUB) on `mps2-an385` and a Cortex-M0 on `microbit`. The toolchain is
Debian's gcc-arm-none-eabi with newlib, the emulator qemu-system-arm.
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_sim.runners.bare_metal import (
    Firmware,
    absent_tools,
    build_program,
    function_sizes,
    run_tool,
)
from firmware_sim.runners.harness import CompiledEstimator

SOURCES = Path(__file__).with_name("cortex_m")
PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
FLOAT_HELPER = re.compile(r"^__aeabi_(f|d|[il]2[fd]|ui2[fd]|ul2[fd]|[fd]2)")
DIVISION_HELPER = re.compile(r"^__aeabi_(u?idiv|u?idivmod|u?ldivmod)$|^__(u?div|u?mod)[sd]i3$")
LIBM = {"sqrt", "sqrtf", "exp", "expf", "log", "logf", "pow", "powf", "cbrt", "cbrtf",
        "fabs", "fabsf"}


@dataclass(frozen=True)
class Core:
    """A core, the QEMU machine that has it, its flags and its memory."""

    name: str
    cpu: str
    machine: str
    flags: tuple[str, ...]
    flash: tuple[int, int]  # origin, length
    ram: tuple[int, int]


CORES = {
    "m4": Core("Cortex-M4F", "cortex-m4", "mps2-an386",
               ("-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"),
               (0x00000000, 0x400000), (0x20000000, 0x400000)),
    "m3": Core("Cortex-M3", "cortex-m3", "mps2-an385",
               ("-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"),
               (0x00000000, 0x400000), (0x20000000, 0x400000)),
    "m0": Core("Cortex-M0", "cortex-m0", "microbit",
               ("-mcpu=cortex-m0", "-mthumb", "-mfloat-abi=soft"),
               (0x00000000, 0x40000), (0x20000000, 0x4000)),
}
STACK_SIZE = 0x800


def missing_tools() -> str | None:
    """None when the toolchain and the emulator are here, else what to do about it."""
    return absent_tools(("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm"), {},
                        PACKAGES)


def build_firmware(generated: Path, lib: CompiledEstimator, core: str,
                   inputs: dict[str, np.ndarray], steps: int, report: bool) -> Firmware:
    """The test program (bare_metal/main.c with cortex_m/'s startup, vectors and semihosting)
    for `core`, linked with newlib-nano by a linker script of the machine's memory."""
    spec = CORES[core]
    build_dir, objects = build_program(
        generated, lib, inputs, steps, report, tag=f"cortex_{core}", compiler="arm-none-eabi-gcc",
        flags=spec.flags, own=SOURCES, files={"link.ld": linker_script(core)},
        link_flags=list(LINK_FLAGS))
    return Firmware(build_dir / "firmware.elf", spec.name, emulator(core),
                    "arm-none-eabi-", build_dir, steps, report, objects)


#: How every Cortex-M program links: our startup, newlib-nano, the machine's linker script.
LINK_FLAGS = ("-nostartfiles", "--specs=nano.specs", "--specs=nosys.specs", "-T{work}/link.ld",
              "-Wl,--gc-sections", "-lm")


def linker_script(core: str) -> str:
    """cortex_m/link.ld.in filled in with the memory of the core's machine."""
    spec = CORES[core]
    script = (SOURCES / "link.ld.in").read_text()
    for key, value in {"MACHINE": spec.machine, "FLASH_ORIGIN": hex(spec.flash[0]),
                       "FLASH_LENGTH": hex(spec.flash[1]), "RAM_ORIGIN": hex(spec.ram[0]),
                       "RAM_LENGTH": hex(spec.ram[1]), "STACK_SIZE": hex(STACK_SIZE)}.items():
        script = script.replace(f"@{key}@", value)
    return script


def emulator(core: str) -> tuple[str, ...]:
    """The QEMU command that runs the core, up to -kernel."""
    spec = CORES[core]
    return ("qemu-system-arm", "-machine", spec.machine, "-cpu", spec.cpu)


def code_bytes_at_os(generated: Path, name: str, core: str) -> int:
    """Bytes of code of the estimator's object file built with -Os for `core` (the size a
    firmware built for size gets; the instruction counts are of -O2 builds)."""
    with tempfile.TemporaryDirectory() as tmp:
        obj = Path(tmp) / f"{name}.o"
        run_tool(["arm-none-eabi-gcc", *CORES[core].flags, "-std=c99", "-Os",
                  "-ffunction-sections", "-fdata-sections", f"-I{generated}", "-c",
                  str(generated / f"{name}.c"), "-o", str(obj)], f"compiling {name} at -Os")
        out = run_tool(["arm-none-eabi-size", str(obj)], "size").splitlines()[-1]
    return int(out.split()[0])


def linked_library_routines(firmware: Firmware) -> list[str]:
    """The run-time helpers (__aeabi_*, libgcc's __*) and libm functions in the program."""
    names = function_sizes(firmware)
    return sorted(n for n in names if n.startswith("__aeabi_") or n in LIBM
                  or re.match(r"^__(mul|ash|lsh|clz|ctz|div|mod|udiv|umod)", n))


def worst_stack(firmware: Firmware, root: str) -> tuple[int, list[str]]:
    """Worst-case stack bytes from `root` through the call graph: each function's frame from
    -fstack-usage, calls from the disassembly. Library functions (no .su) count their frames
    as 0 and are named in the path so that a reader sees them."""
    frames: dict[str, int] = {}
    for su in firmware.build_dir.glob("*.su"):
        for line in su.read_text().splitlines():
            location, size, _ = line.split("\t")
            frames[location.rsplit(":", 1)[-1]] = int(size)
    disassembly = run_tool(["arm-none-eabi-objdump", "-d", str(firmware.elf)], "objdump")
    calls: dict[str, set[str]] = {}
    current = None
    for line in disassembly.splitlines():
        header = re.match(r"^[0-9a-f]+ <([^>]+)>:$", line)
        if header:
            current = header.group(1)
            calls.setdefault(current, set())
            continue
        call = re.search(r"\bbl[x]?\s+[0-9a-f]+ <([^>+]+)>", line)
        if call and current:
            calls[current].add(call.group(1))

    def deepest(name: str, seen: frozenset) -> tuple[int, list[str]]:
        best = (0, [])
        for callee in sorted(calls.get(name, ())):
            if callee not in seen:
                depth, path = deepest(callee, seen | {callee})
                best = max(best, (depth, path))
        return frames.get(name, 0) + best[0], [name, *best[1]]

    return deepest(root, frozenset({root}))
