"""The generated C of one estimator on an emulated Cortex-M (processor in the loop): the same
runs as codegen/verify/host.py, built by arm-none-eabi-gcc and run on QEMU, the records
streamed through semihosting files (firmware_sim/runners/pil.py). The structs have the same layout
on the cores as on the host (AAPCS aligns double to 8 bytes, as x86-64 and AArch64 do)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.errors import UserError
from codegen.verify.directory import Found
from codegen.verify.references import Columns
from firmware_sim.runners import pil
from firmware_sim.runners.cortex_m import missing_tools
from firmware_sim.runners.harness import CompiledEstimator


class CoreRunner:
    """One estimator on one core; the host build `lib` gives the struct layouts."""

    def __init__(self, found: Found, support: list[Path], core: str,
                 lib: CompiledEstimator) -> None:
        problem = missing_tools()
        if problem:
            raise UserError(f"--core {core}: {problem}")
        self.core, self.lib = core, lib
        self.sources = [found.source, *support]
        self.header_dir = found.header.parent

    def quantize(self, inputs: Columns) -> Columns:
        return self.lib.quantize(inputs) if self.lib.frac_bits else inputs

    def values(self, outputs: Columns) -> Columns:
        return self.lib.to_float(outputs) if self.lib.frac_bits else outputs

    def _records(self, dtype: np.dtype, columns: dict[str, Columns], count: int) -> np.ndarray:
        records = np.zeros(count, dtype=dtype)
        for part, values in columns.items():
            for field in dtype[part].names:
                records[part][field] = values.get(field, 0)
        return records

    def one_step(self, states: Columns, inputs: Columns) -> tuple[Columns, Columns]:
        state, inp, out = (self.lib.dtype(s) for s in ("state", "input", "output"))
        count = len(inputs["x"])
        records = self._records(np.dtype([("state", state), ("input", inp)], align=True),
                                {"state": states, "input": inputs}, count)
        program = pil.pil_program(self.core, self.lib.name, self.sources, self.header_dir, True)
        _, back = pil.run_pil(program, records,
                              np.dtype([("output", out), ("state", state)], align=True), count)
        return ({f: back["output"][f].copy() for f in out.names},
                {f: back["state"][f].copy() for f in state.names})

    def trace(self, inputs: Columns) -> tuple[Columns, Columns]:
        state, inp, out = (self.lib.dtype(s) for s in ("state", "input", "output"))
        count = len(inputs["x"])
        records = self._records(np.dtype([("input", inp)], align=True), {"input": inputs},
                                count)
        program = pil.pil_program(self.core, self.lib.name, self.sources, self.header_dir,
                                  False)
        first, back = pil.run_pil(program, records,
                                  np.dtype([("output", out), ("state", state)], align=True),
                                  count, head=state)
        states = {f: np.concatenate([first[f], back["state"][f]]) for f in state.names}
        return {f: back["output"][f].copy() for f in out.names}, states
