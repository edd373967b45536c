"""Run a generated estimator as a stand-alone program built with any compiler flags.

Used for the sanitizer builds (-fsanitize=undefined,address), which cannot be loaded into the
Python process: inputs go in on stdin and outputs come back on stdout, in the struct layout
that the cffi build reports.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from firmware_sim.runners.harness import build, cache_dir

SANITIZE_FLAGS = ("-fsanitize=undefined,address", "-fno-sanitize-recover=all", "-g", "-O1",
                  "-ffp-contract=off")


def _driver_source(name: str) -> str:
    return f"""#include <stdio.h>
#include <stdlib.h>
#include "{name}.h"

int main(void)
{{
    size_t count = 0u;
    {name}_state_t state;
    {name}_input_t *in;
    {name}_output_t *out;
    if (fread(&count, sizeof count, 1u, stdin) != 1u || count == 0u) return 3;
    in = malloc(count * sizeof *in);
    out = malloc(count * sizeof *out);
    if (in == NULL || out == NULL) return 4;
    if (fread(in, sizeof *in, count, stdin) != count) return 3;
    {name}_init(&state, &in[0]);
    {name}_run(&state, in, out, count);
    if (fwrite(out, sizeof *out, count, stdout) != count) return 5;
    free(in);
    free(out);
    return 0;
}}
"""


@dataclass(frozen=True)
class NativeProgram:
    """A stand-alone build of one estimator: feed it input streams, get the outputs back."""

    name: str
    program: Path
    in_dtype: np.dtype
    out_dtype: np.dtype
    flags: tuple[str, ...]

    def run(self, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """init with the first sample, then NAME_run over all; RuntimeError with the
        program's (sanitizer's) messages if it fails or prints anything."""
        count = len(next(iter(inputs.values())))
        packed = np.zeros(count, dtype=self.in_dtype)
        for field in self.in_dtype.names:
            packed[field] = inputs[field]
        payload = np.uint64(count).tobytes() + packed.tobytes()
        ran = subprocess.run([str(self.program)], input=payload, capture_output=True,
                             check=False, timeout=600)
        if ran.returncode != 0 or ran.stderr:
            raise RuntimeError(f"{self.name} built with {' '.join(self.flags)} exited with "
                               f"{ran.returncode}:\n{ran.stderr.decode(errors='replace')}")
        result = np.frombuffer(ran.stdout, dtype=self.out_dtype)
        return {field: result[field].copy() for field in self.out_dtype.names}


def native_program(directory: str | Path, name: str,
                   flags: tuple[str, ...] = SANITIZE_FLAGS) -> NativeProgram:
    """Compile `directory` with `flags` and a driver, once per content (in the cffi cache)."""
    directory = Path(directory).resolve()
    layout = build(directory, name)
    sources = sorted(directory.glob("*.c"))
    digest = hashlib.sha256()
    for part in [_driver_source(name), *(p.read_text() for p in sources),
                 *(p.read_text() for p in sorted(directory.glob("*.h"))), *flags]:
        digest.update(part.encode())
    program = cache_dir() / f"native_{name}_{digest.hexdigest()[:16]}"
    if not program.exists():
        program.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            driver = Path(tmp) / "driver.c"
            driver.write_text(_driver_source(name))
            built = program.with_name(f"{program.name}.tmp-{os.getpid()}")
            compiled = subprocess.run(
                ["cc", "-std=c99", *flags, f"-I{directory}", str(driver),
                 *(str(p) for p in sources), "-o", str(built), "-lm"],
                capture_output=True, text=True, check=False)
            if compiled.returncode != 0:
                raise RuntimeError(f"compiling {name} with {' '.join(flags)} failed:\n"
                                   f"{compiled.stderr}")
            os.replace(built, program)
    return NativeProgram(name, program, layout.dtype("input"), layout.dtype("output"), flags)


def run_native(directory: str | Path, name: str, inputs: dict[str, np.ndarray],
               flags: tuple[str, ...] = SANITIZE_FLAGS) -> dict[str, np.ndarray]:
    """One run of a stand-alone build (compiled once per content) over `inputs`."""
    return native_program(directory, name, flags).run(inputs)
