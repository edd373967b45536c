"""Build a generated estimator into a bare-metal Cortex-M test program, run it on QEMU, and
measure what a firmware engineer asks: outputs (bit for bit), instructions per step, code and
data size, worst-case stack, and the library routines linked.

Three cores: a Cortex-M4F on QEMU's `mps2-an386` machine, a Cortex-M3 (ARMv7-M without the DSP
extension: no QADD/QSUB) on `mps2-an385` and a Cortex-M0 on `microbit`. The toolchain is
Debian's gcc-arm-none-eabi with newlib, the emulator qemu-system-arm.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from firmware_sim.harness import STRICT_WARNINGS, CompiledEstimator, cache_dir

SOURCES = Path(__file__).with_name("cortex_m")
PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")
INSTALL_HINT = ("apt-get update && apt-get install -y " + " ".join(PACKAGES))
OPTIMISE = ("-std=c99", "-O2", "-g", "-ffunction-sections", "-fdata-sections", "-ffp-contract=off")
EMULATOR_TIMEOUT = 120.0  # seconds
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
    absent = [tool for tool in ("arm-none-eabi-gcc", "arm-none-eabi-size", "qemu-system-arm")
              if shutil.which(tool) is None]
    if not absent:
        return None
    return f"{', '.join(absent)} not found; install them with: {INSTALL_HINT}"


@dataclass
class Firmware:
    """A linked test program and what its build left behind."""

    elf: Path
    core: Core
    build_dir: Path
    steps: int
    report: bool
    objects: list[Path] = field(default_factory=list)


def _table_source(lib: CompiledEstimator, inputs: dict[str, np.ndarray], c_type: str) -> str:
    """The scenario as a const table of NAME_input_t, values exact (hex floats for float)."""
    count = len(inputs["x"])

    def literal(value: float | int) -> str:
        if c_type == "int32_t":
            return f"{int(value)}" if value != -(2**31) else "(-2147483647 - 1)"
        text = float(value).hex()
        return f"{text}f" if c_type == "float" else text

    rows = ",\n".join("    {" + ", ".join(literal(inputs[f][k]) for f in ("x", "p_r", "p_l"))
                      + "}" for k in range(count))
    return (f'#include <stddef.h>\n#include "{lib.name}.h"\n\n'
            f"const {lib.name}_input_t scenario[{count}] = {{\n{rows}\n}};\n"
            f"const size_t scenario_count = {count}u;\n")


def _c_type(header: str, name: str) -> str:
    match = re.search(r"typedef struct \{\s*(\w+) x;", header)
    if not match:
        raise RuntimeError(f"{name}.h: cannot find the input struct")
    return match.group(1)


def build_firmware(generated: Path, lib: CompiledEstimator, core: str,
                   inputs: dict[str, np.ndarray], steps: int, report: bool) -> Firmware:
    """Compile the generated directory, the table and the test program for `core`, cached
    by content in the cffi cache directory."""
    spec = CORES[core]
    header = (generated / f"{lib.name}.h").read_text()
    table = _table_source(lib, inputs, _c_type(header, lib.name))
    generated_sources = sorted(generated.glob("*.c"))
    own = [*sorted(SOURCES.glob("*.[ch]")), SOURCES / "link.ld.in"]
    digest = hashlib.sha256()
    for part in [table, spec.name, str(steps), str(report), *spec.flags,
                 *(p.read_text() for p in [*generated_sources, *own,
                                           *sorted(generated.glob("*.h"))])]:
        digest.update(part.encode())
    build_dir = cache_dir() / f"cortex_{lib.name}_{core}_{digest.hexdigest()[:16]}"
    elf = build_dir / "firmware.elf"
    sources = [*generated_sources, SOURCES / "main.c", SOURCES / "startup.c",
               SOURCES / "semihosting.c"]
    objects = [build_dir / f"{p.stem}.o" for p in sources] + [build_dir / "table.o"]
    if elf.exists():
        return Firmware(elf, spec, build_dir, steps, report, objects)
    with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
        work = Path(tmp)
        (work / "table.c").write_text(table)
        script = (SOURCES / "link.ld.in").read_text()
        for key, value in {"MACHINE": spec.machine, "FLASH_ORIGIN": hex(spec.flash[0]),
                           "FLASH_LENGTH": hex(spec.flash[1]), "RAM_ORIGIN": hex(spec.ram[0]),
                           "RAM_LENGTH": hex(spec.ram[1]), "STACK_SIZE": hex(STACK_SIZE)}.items():
            script = script.replace(f"@{key}@", value)
        (work / "link.ld").write_text(script)
        defines = [f"-DESTIMATOR={lib.name}", f'-DESTIMATOR_HEADER="{lib.name}.h"',
                   f"-DSTEPS={steps}", f"-DREPORT={int(report)}"]
        for source, obj in zip([*sources, work / "table.c"],
                               [work / o.name for o in objects], strict=True):
            strict = (STRICT_WARNINGS if source.parent == generated
                      else ("-Wall", "-Wextra", "-Werror"))
            _run(["arm-none-eabi-gcc", *spec.flags, *OPTIMISE, *strict, "-fstack-usage",
                  *defines, f"-I{generated}", f"-I{SOURCES}", "-c", str(source), "-o",
                  str(obj)], f"compiling {source.name} for {spec.name}")
        _run(["arm-none-eabi-gcc", *spec.flags, "-nostartfiles", "--specs=nano.specs",
              "--specs=nosys.specs", f"-T{work / 'link.ld'}", "-Wl,--gc-sections",
              f"-Wl,-Map={work / 'firmware.map'}", *(str(work / o.name) for o in objects),
              "-lm", "-o", str(work / "firmware.elf")], f"linking for {spec.name}")
        build_dir.parent.mkdir(parents=True, exist_ok=True)
        shutil.rmtree(build_dir, ignore_errors=True)
        shutil.copytree(work, build_dir)
    return Firmware(elf, spec, build_dir, steps, report, objects)


def _run(command: list[str], what: str) -> str:
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{what} failed:\n{' '.join(command)}\n{done.stderr}")
    return done.stdout


def _qemu(firmware: Firmware, extra: tuple[str, ...] = ()) -> str:
    """Run the program; returns what it wrote through semihosting (into a file, so that
    QEMU's own messages stay apart)."""
    with tempfile.TemporaryDirectory() as tmp:
        written = Path(tmp) / "semihosting.txt"
        command = ["qemu-system-arm", "-machine", firmware.core.machine, "-cpu",
                   firmware.core.cpu, "-nographic", "-monitor", "none", "-serial", "none",
                   "-chardev", f"file,id=semihosting,path={written}",
                   "-semihosting-config", "enable=on,target=native,chardev=semihosting",
                   *extra, "-kernel", str(firmware.elf)]
        try:
            done = subprocess.run(command, capture_output=True, text=True, check=False,
                                  timeout=EMULATOR_TIMEOUT)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"{firmware.elf} on {firmware.core.machine} did not finish in "
                               f"{EMULATOR_TIMEOUT:g} s") from None
        text = written.read_text() if written.exists() else ""
    if done.returncode != 0 or "FAULT" in text:
        raise RuntimeError(f"{firmware.elf} on {firmware.core.machine} failed "
                           f"(exit {done.returncode}):\n{text[-2000:]}{done.stderr}")
    return text


@dataclass(frozen=True)
class Report:
    outputs: dict[str, np.ndarray]
    stack_high_water: int  # bytes of the painted stack that the whole program touched


def run_report(firmware: Firmware, lib: CompiledEstimator) -> Report:
    """Run a REPORT build and decode its lines into the host layout of NAME_output_t."""
    if not firmware.report:
        raise ValueError(f"{firmware.elf} was built without REPORT: it prints nothing")
    text = _qemu(firmware)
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


def executed_instructions(firmware: Firmware) -> tuple[int, dict[str, int]]:
    """Instructions executed by the whole run, in total and per function, inlined kernels by
    their own name: QEMU translates one instruction per block (-singlestep) and logs every
    block it executes; addr2line names the innermost function of each address."""
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "exec.log"
        _qemu(firmware, ("-singlestep", "-d", "exec,nochain", "-D", str(log)))
        pcs = re.findall(r"^Trace \d+: \w+ \[\w+/(\w+)/", log.read_text(), re.M)
    addresses, hits = np.unique(np.array([int(a, 16) for a in pcs], dtype=np.int64),
                                return_counts=True)
    names = _run(["arm-none-eabi-addr2line", "-f", "-e", str(firmware.elf),
                  *(hex(a) for a in addresses)], "addr2line").splitlines()[::2]
    counts: dict[str, int] = {}
    for name, count in zip(names, hits, strict=True):
        counts[name] = counts.get(name, 0) + int(count)
    return len(pcs), counts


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
    out = _run(["arm-none-eabi-size", "-t", *map(str, own)], "size").splitlines()[-1]
    text, data, bss = (int(v) for v in out.split()[:3])
    return {"estimator_text": text, "estimator_data": data, "estimator_bss": bss}


def function_sizes(firmware: Firmware) -> dict[str, int]:
    """Code bytes per function of the linked program (nm --print-size)."""
    listing = _run(["arm-none-eabi-nm", "--print-size", "--size-sort", "--defined-only",
                    str(firmware.elf)], "nm")
    result = {}
    for line in listing.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2].lower() == "t":
            result[parts[3]] = int(parts[1], 16)
    return result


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
    disassembly = _run(["arm-none-eabi-objdump", "-d", str(firmware.elf)], "objdump")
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
