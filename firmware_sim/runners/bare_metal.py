"""What the bare-metal test programs share, whatever the core (runners/cortex_m.py,
runners/riscv.py): the scenario put into flash as a C table, the test program that feeds it
through NAME_step (bare_metal/), running it on QEMU with its semihosting output kept
apart from QEMU's own messages, decoding what it reports, and counting the instructions it
executes. Only the compiler, the startup code and the emulator's machine differ per core."""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from firmware_sim.runners.harness import (
    STRICT_WARNINGS,
    CompiledEstimator,
    cache_dir,
    publish_directory,
)

SOURCES = Path(__file__).with_name("bare_metal")  # main.c, the stack's paint, semihosting.h
EMULATOR_TIMEOUT = 120.0  # seconds
OPTIMISE = ("-std=c99", "-O2", "-g", "-ffunction-sections", "-fdata-sections", "-ffp-contract=off")
OWN_WARNINGS = ("-Wall", "-Wextra", "-Werror")  # the test program's own files


def absent_tools(programs: Sequence[str], files: Mapping[str, Path],
                 packages: Sequence[str]) -> str | None:
    """None when every program is on the PATH and every file (by name) is there, else which
    are not and the apt-get line that installs `packages`."""
    absent = [p for p in programs if shutil.which(p) is None]
    absent += [name for name, path in files.items() if not path.exists()]
    if not absent:
        return None
    return (f"{', '.join(absent)} not found; install them with: apt-get update && "
            f"apt-get install -y {' '.join(packages)}")


@dataclass
class Firmware:
    """A linked test program, how to run it and what its build left behind."""

    elf: Path
    core: str  # the core's name, for messages
    emulator: tuple[str, ...]  # the QEMU command up to -kernel
    tools: str  # the binutils prefix, e.g. "arm-none-eabi-"
    build_dir: Path
    steps: int
    report: bool
    objects: list[Path] = field(default_factory=list)


def table_source(lib: CompiledEstimator, header: str, inputs: dict[str, np.ndarray]) -> str:
    """The scenario as a const table of NAME_input_t, values exact (hex floats for float)."""
    match = re.search(r"typedef struct \{\s*(\w+) x;", header)
    if not match:
        raise RuntimeError(f"{lib.name}.h: cannot find the input struct")
    c_type = match.group(1)
    count = len(inputs["x"])

    def literal(value: float | int) -> str:
        if c_type == "int32_t":
            return f"{int(value)}" if value != -(2**31) else "(-2147483647 - 1)"
        text = float(value).hex()
        return f"{text}f" if c_type == "float" else text

    rows = ",\n".join("    {" + ", ".join(literal(inputs[f][k]) for f in ("x", "p_r", "p_l"))
                      + "}" for k in range(count))
    return (f'#include "scenario.h"\n\n'
            f"const {lib.name}_input_t scenario[{count}] IN_FLASH = {{\n{rows}\n}};\n"
            f"const size_t scenario_count = {count}u;\n")


def build_program(generated: Path, lib: CompiledEstimator, inputs: dict[str, np.ndarray],
                  steps: int, report: bool, *, tag: str, compiler: str, flags: tuple[str, ...],
                  own: Path, link_flags: list[str],
                  files: dict[str, str] | None = None) -> tuple[Path, list[Path]]:
    """Compile the generated directory (strict warnings, -Werror), the scenario table, the
    shared test program (bare_metal/) and the C files of the core's folder `own`, and link
    them into build_dir/firmware.elf; returns (build_dir, objects). Cached by content in the
    cffi cache directory. `files` are written beside the objects before linking (a linker
    script); "{work}" in `link_flags` (which follow the objects) names that directory."""
    table = table_source(lib, (generated / f"{lib.name}.h").read_text(), inputs)
    generated_sources = sorted(generated.glob("*.c"))
    sources = [*generated_sources, *sorted(SOURCES.glob("*.c")), *sorted(own.glob("*.c"))]
    digest = hashlib.sha256()
    for part in [table, tag, str(steps), str(report), compiler, *flags, *link_flags,
                 *(files or {}).values(),
                 *(p.read_text() for p in [*sources, *sorted(generated.glob("*.h")),
                                           *sorted(SOURCES.glob("*.h")),
                                           *sorted(own.glob("*.h"))])]:
        digest.update(part.encode())
    build_dir = cache_dir() / f"{tag}_{lib.name}_{digest.hexdigest()[:16]}"
    objects = [build_dir / f"{p.stem}.o" for p in sources] + [build_dir / "table.o"]
    if (build_dir / "firmware.elf").exists():
        return build_dir, objects
    with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
        work = Path(tmp)
        (work / "table.c").write_text(table)
        for name, text in (files or {}).items():
            (work / name).write_text(text)
        defines = [f"-DESTIMATOR={lib.name}", f'-DESTIMATOR_HEADER="{lib.name}.h"',
                   f"-DSTEPS={steps}", f"-DREPORT={int(report)}"]
        for source, obj in zip([*sources, work / "table.c"], [work / o.name for o in objects],
                               strict=True):
            warnings = STRICT_WARNINGS if source.parent == generated else OWN_WARNINGS
            run_tool([compiler, *flags, *OPTIMISE, *warnings, "-fstack-usage", *defines,
                      f"-I{generated}", f"-I{SOURCES}", f"-I{own}", "-c",
                      str(source), "-o", str(obj)], f"compiling {source.name} for {tag}")
        run_tool([compiler, *flags, *(str(work / o.name) for o in objects),
                  *(f.replace("{work}", str(work)) for f in link_flags),
                  f"-Wl,-Map={work / 'firmware.map'}", "-o", str(work / "firmware.elf")],
                 f"linking for {tag}")
        publish_directory(work, build_dir)
    return build_dir, objects


def run_tool(command: list[str], what: str) -> str:
    """Run a build tool; its stdout, or an error that shows the command and its stderr."""
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{what} failed:\n{' '.join(command)}\n{done.stderr}")
    return done.stdout


def run_qemu(firmware: Firmware, extra: tuple[str, ...] = ()) -> str:
    """Run the program; returns what it wrote through semihosting (into a file, so that
    QEMU's own messages stay apart). A non-zero exit or a FAULT line is an error."""
    returncode, text, stderr = emulate(firmware, extra)
    if returncode != 0 or "FAULT" in text:
        raise RuntimeError(f"{firmware.elf} on {firmware.core} failed "
                           f"(exit {returncode}):\n{text[-2000:]}{stderr}")
    return text


def emulate(firmware: Firmware, extra: tuple[str, ...] = (),
            cwd: Path | None = None) -> tuple[int, str, str]:
    """Run the program on QEMU in `cwd` (where its semihosting file calls land): its exit
    status, what it wrote through semihosting, and QEMU's own stderr."""
    with tempfile.TemporaryDirectory() as tmp:
        written = Path(tmp) / "semihosting.txt"
        command = [*firmware.emulator, "-nographic", "-monitor", "none", "-serial", "none",
                   "-chardev", f"file,id=semihosting,path={written}",
                   "-semihosting-config", "enable=on,target=native,chardev=semihosting",
                   *extra, "-kernel", str(firmware.elf)]
        try:
            done = subprocess.run(command, capture_output=True, text=True, check=False,
                                  timeout=EMULATOR_TIMEOUT, cwd=cwd)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"{firmware.elf} on {firmware.core} did not finish in "
                               f"{EMULATOR_TIMEOUT:g} s") from None
        text = written.read_text() if written.exists() else ""
    return done.returncode, text, done.stderr


@dataclass(frozen=True)
class Report:
    outputs: dict[str, np.ndarray]
    stack_high_water: int  # bytes of the painted stack that the whole program touched


def run_report(firmware: Firmware, lib: CompiledEstimator) -> Report:
    """Run a REPORT build on QEMU and decode what it reports."""
    if not firmware.report:
        raise ValueError(f"{firmware.elf} was built without REPORT: it prints nothing")
    return decode_report(firmware, lib, run_qemu(firmware))


def decode_report(firmware: Firmware, lib: CompiledEstimator, text: str) -> Report:
    """The lines of a REPORT run, one of hex words per step and a STACK line, in the host
    layout of NAME_output_t."""
    lines = text.strip().splitlines()
    if not lines or not lines[-1].startswith("STACK "):
        raise RuntimeError(f"{firmware.elf}: no STACK line in its output:\n{text[-500:]}")
    words = np.array([[int(w, 16) for w in line.split()] for line in lines[:-1]],
                     dtype=np.uint32)
    dtype = lib.dtype("output")
    if words.shape != (firmware.steps, dtype.itemsize // 4):
        raise RuntimeError(f"{firmware.elf}: {words.shape} words, expected "
                           f"{(firmware.steps, dtype.itemsize // 4)}")
    records = np.frombuffer(words.tobytes(), dtype=dtype)
    return Report({f: records[f].copy() for f in dtype.names}, int(lines[-1].split()[1], 16))


def executed_addresses(firmware: Firmware) -> np.ndarray:
    """The address of every instruction the run executes, in order: QEMU translates one
    instruction per block (-singlestep) and logs every block it executes."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "exec.log"
        run_qemu(firmware, ("-singlestep", "-d", "exec,nochain", "-D", str(log)))
        pcs = re.findall(r"^Trace \d+: \w+ \[\w+/(\w+)/", log.read_text(), re.M)
    return np.array([int(a, 16) for a in pcs], dtype=np.int64)


def executed_instructions(firmware: Firmware) -> tuple[int, dict[str, int]]:
    """Instructions executed by the whole run, in total and per function, inlined kernels by
    their own name (addr2line names the innermost function of each address)."""
    pcs = executed_addresses(firmware)
    addresses, hits = np.unique(pcs, return_counts=True)
    names = run_tool([f"{firmware.tools}addr2line", "-f", "-e", str(firmware.elf),
                      *(hex(a) for a in addresses)], "addr2line").splitlines()[::2]
    counts: dict[str, int] = {}
    for name, count in zip(names, hits, strict=True):
        counts[name] = counts.get(name, 0) + int(count)
    return len(pcs), counts


def instructions_between_calls(firmware: Firmware, function: str) -> np.ndarray:
    """Instructions from each entry into `function` to the next (one step and the test
    program's loop around it): the cost of every single step, where per_step_instructions
    gives their mean."""
    symbols = run_tool([f"{firmware.tools}nm", str(firmware.elf)], "nm").splitlines()
    entry = next(int(line.split()[0], 16) for line in symbols if line.split()[-1] == function)
    pcs = executed_addresses(firmware)
    return np.diff(np.flatnonzero((pcs & ~1) == (entry & ~1)))


def per_step_instructions(short: Firmware, long: Firmware) -> tuple[float, dict[str, float]]:
    """(instructions per step, per function per step) from two runs of K and 2K steps: the
    difference cancels start-up and init."""
    total_short, by_short = executed_instructions(short)
    total_long, by_long = executed_instructions(long)
    steps = long.steps - short.steps
    per_function = {n: (by_long.get(n, 0) - by_short.get(n, 0)) / steps
                    for n in set(by_long) | set(by_short)}
    return (total_long - total_short) / steps, {n: v for n, v in per_function.items() if v}


def sizes(firmware: Firmware, names: list[str]) -> dict[str, int]:
    """Bytes of code (text), data and bss of the estimator's own object files."""
    own = [o for o in firmware.objects if o.stem in names]
    out = run_tool([f"{firmware.tools}size", "-t", *map(str, own)], "size").splitlines()[-1]
    text, data, bss = (int(v) for v in out.split()[:3])
    return {"estimator_text": text, "estimator_data": data, "estimator_bss": bss}


def function_sizes(firmware: Firmware) -> dict[str, int]:
    """Code bytes per function of the linked program (nm --print-size)."""
    listing = run_tool([f"{firmware.tools}nm", "--print-size", "--size-sort", "--defined-only",
                        str(firmware.elf)], "nm")
    result = {}
    for line in listing.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2].lower() == "t":
            result[parts[3]] = int(parts[1], 16)
    return result
