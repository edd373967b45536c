"""Run a generated estimator as a stand-alone program built with any compiler flags.

Used for the sanitizer builds (-fsanitize=undefined,address), which cannot be loaded into the
Python process: inputs go in on stdin and outputs come back on stdout, in the struct layout
that the cffi build reports.
"""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

import numpy as np

from firmware_sim.harness import build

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


def run_native(directory: str | Path, name: str, inputs: dict[str, np.ndarray],
               flags: tuple[str, ...] = SANITIZE_FLAGS) -> dict[str, np.ndarray]:
    """Compile `directory` with `flags` and a driver, run it over `inputs`, return outputs.

    Raises RuntimeError with the compiler's or the program's (sanitizer's) messages on failure.
    """
    directory = Path(directory).resolve()
    layout = build(directory, name)
    in_dtype, out_dtype = layout.dtype("input"), layout.dtype("output")
    count = len(next(iter(inputs.values())))
    packed = np.zeros(count, dtype=in_dtype)
    for field in in_dtype.names:
        packed[field] = inputs[field]
    with tempfile.TemporaryDirectory() as tmp:
        driver = Path(tmp) / "driver.c"
        driver.write_text(_driver_source(name))
        program = Path(tmp) / "driver"
        sources = [str(driver), *(str(p) for p in sorted(directory.glob("*.c")))]
        compiled = subprocess.run(
            ["cc", "-std=c99", *flags, f"-I{directory}", *sources, "-o", str(program), "-lm"],
            capture_output=True, text=True, check=False)
        if compiled.returncode != 0:
            raise RuntimeError(f"compiling {name} with {' '.join(flags)} failed:\n"
                               f"{compiled.stderr}")
        payload = np.uint64(count).tobytes() + packed.tobytes()
        ran = subprocess.run([str(program)], input=payload, capture_output=True, check=False,
                             timeout=600)
        if ran.returncode != 0 or ran.stderr:
            raise RuntimeError(f"{name} built with {' '.join(flags)} exited with "
                               f"{ran.returncode}:\n{ran.stderr.decode(errors='replace')}")
    result = np.frombuffer(ran.stdout, dtype=out_dtype)
    return {field: result[field].copy() for field in out_dtype.names}
