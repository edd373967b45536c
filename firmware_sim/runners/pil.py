"""Programs of any C sources on an emulated Cortex-M, with the core's startup, vectors and
semihosting (cortex_m/), built by firmware_sim/runners/cortex_m.py's compiler, flags and linker
script: the processor-in-the-loop runner of `smo-codegen verify --core` (pil/main.c, fed
through semihosting files), and a generated test bench with its printf sent to the
emulator's semihosting output (pil/newlib_stubs.c)."""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

import numpy as np

from firmware_sim.runners.bare_metal import OPTIMISE, OWN_WARNINGS, Firmware, emulate, run_tool
from firmware_sim.runners.bare_metal import SOURCES as BARE_METAL
from firmware_sim.runners.cortex_m import CORES, LINK_FLAGS, emulator, linker_script
from firmware_sim.runners.cortex_m import SOURCES as CORTEX_M
from firmware_sim.runners.harness import STRICT_WARNINGS, cache_dir, publish_directory

PIL = Path(__file__).with_name("pil")
COMPILER = "arm-none-eabi-gcc"


def build(core: str, tag: str, generated: list[Path], own: list[Path],
          include_dirs: list[Path], defines: list[str], link: tuple[str, ...] = ()) -> Firmware:
    """Link `generated` (strict warnings, -Werror) and `own` sources with the core's startup
    into one program (`link`: extra link flags); cached by content."""
    spec = CORES[core]
    board = [BARE_METAL / "stack.c", *sorted(CORTEX_M.glob("*.c"))]
    sources = [*generated, *own, *board]
    includes = [*include_dirs, BARE_METAL, CORTEX_M, PIL]
    script = linker_script(core)
    digest = hashlib.sha256()
    for part in [tag, core, script, *defines, *link, *spec.flags, *(p.read_text() for p in sources),
                 *(p.read_text() for d in includes for p in sorted(d.glob("*.h")))]:
        digest.update(part.encode())
    build_dir = cache_dir() / f"{tag}_{core}_{digest.hexdigest()[:16]}"
    objects = [build_dir / f"{i:02d}_{p.stem}.o" for i, p in enumerate(sources)]
    if not (build_dir / "firmware.elf").exists():
        cache_dir().mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=cache_dir()) as tmp:
            work = Path(tmp)
            (work / "link.ld").write_text(script)
            for source, obj in zip(sources, objects, strict=True):
                warnings = STRICT_WARNINGS if source in generated else OWN_WARNINGS
                run_tool([COMPILER, *spec.flags, *OPTIMISE, *warnings, *defines,
                          *(f"-I{d}" for d in includes), "-c", str(source),
                          "-o", str(work / obj.name)], f"compiling {source.name} for {core}")
            run_tool([COMPILER, *spec.flags, *link, *(str(work / o.name) for o in objects),
                      *(f.replace("{work}", str(work)) for f in LINK_FLAGS),
                      "-o", str(work / "firmware.elf")], f"linking {tag} for {core}")
            publish_directory(work, build_dir)
    return Firmware(build_dir / "firmware.elf", spec.name, emulator(core), "arm-none-eabi-",
                    build_dir, 0, False, objects)


def pil_program(core: str, name: str, estimator_sources: list[Path], header_dir: Path,
                one_step: bool) -> Firmware:
    """pil/main.c around the estimator `name`: one step from given states (one_step) or a
    closed loop that reports every state."""
    return build(core, f"pil_{name}_{int(one_step)}", estimator_sources,
                 [PIL / "main.c", PIL / "file_io.c"], [header_dir],
                 [f"-DESTIMATOR={name}", f'-DESTIMATOR_HEADER="{name}.h"',
                  f"-DONE_STEP={int(one_step)}"])


def run_pil(firmware: Firmware, records: np.ndarray, out_dtype: np.dtype, out_count: int,
            head: np.dtype | None = None) -> tuple[np.ndarray | None, np.ndarray]:
    """Send `records` (a structured array in the core's layout) and read back `head` (one
    record, when given) then `out_count` records of `out_dtype`."""
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        (work / "pil_in.bin").write_bytes(np.uint32(len(records)).tobytes() + records.tobytes())
        code, text, stderr = emulate(firmware, cwd=work)
        result = work / "pil_out.bin"
        data = result.read_bytes() if result.exists() else b""
    skip = head.itemsize if head is not None else 0
    if code != 0 or len(data) != skip + out_count * out_dtype.itemsize:
        raise RuntimeError(f"{firmware.elf} on {firmware.core} failed (exit {code}, "
                           f"{len(data)} bytes back):\n{text[-2000:]}{stderr}")
    first = np.frombuffer(data[:skip], dtype=head) if head is not None else None
    return first, np.frombuffer(data[skip:], dtype=out_dtype)


def testbench_program(core: str, name: str, directory: Path) -> Firmware:
    """The generated test bench of `name` in `directory` (NAME_testbench.c, NAME_vectors.c and
    the estimator) for the core; printf goes to semihosting through pil/newlib_stubs.c."""
    return build(core, f"testbench_{name}", [directory / f"{name}.c"],
                 [directory / f"{name}_testbench.c", directory / f"{name}_vectors.c",
                  PIL / "newlib_stubs.c"], [directory], [],
                 link=("-u", "_printf_float"))  # newlib-nano prints %g only when asked


def run_testbench(firmware: Firmware) -> tuple[int, str]:
    """Exit status and printed text of a test bench run on QEMU."""
    code, text, stderr = emulate(firmware)
    return code, text + stderr
