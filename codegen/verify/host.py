"""The generated C of one estimator, untouched, compiled on the host with cffi: closed-loop
runs that report the state after every step, and one step from given states."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from codegen.verify.directory import Found
from codegen.verify.references import Columns
from firmware_sim.runners.harness import CompiledEstimator, compile_cached, declarations, frac_bits


def _driver(name: str) -> str:
    """One step from each of `count` states, and a closed loop that keeps every state."""
    return f"""
void {name}_one_step_each(const {name}_state_t *states, const {name}_input_t *in,
    {name}_output_t *out, {name}_state_t *next, size_t count)
{{
    size_t i;
    for (i = 0u; i < count; ++i) {{
        {name}_state_t s = states[i];
        {name}_step(&s, &in[i], &out[i]);
        next[i] = s;
    }}
}}

void {name}_trace(const {name}_input_t *in, {name}_output_t *out, {name}_state_t *states,
    size_t count)
{{
    size_t i;
    {name}_state_t s;
    {name}_init(&s, &in[0]);
    states[0] = s;
    for (i = 0u; i < count; ++i) {{
        {name}_step(&s, &in[i], &out[i]);
        states[i + 1u] = s;
    }}
}}
"""


class HostRunner:
    """One estimator built on the host (-std=c99 -O2 -ffp-contract=off, as the harness)."""

    def __init__(self, found: Found, support: list[Path]) -> None:
        name = found.model.name
        header = found.header.read_text()
        cdef = declarations(header) + (
            f"\nvoid {name}_one_step_each(const {name}_state_t *, const {name}_input_t *, "
            f"{name}_output_t *, {name}_state_t *, size_t);"
            f"\nvoid {name}_trace(const {name}_input_t *, {name}_output_t *, {name}_state_t *, "
            "size_t);")
        module = compile_cached(f"verify_{name}", cdef, f'#include "{name}.h"\n' + _driver(name),
                                [found.source, *support], [found.header.parent])
        self.lib = CompiledEstimator(name, module, frac_bits(header, name))

    def quantize(self, inputs: Columns) -> Columns:
        return self.lib.quantize(inputs) if self.lib.frac_bits else inputs

    def values(self, outputs: Columns) -> Columns:
        return self.lib.to_float(outputs) if self.lib.frac_bits else outputs

    def one_step(self, states: Columns, inputs: Columns) -> tuple[Columns, Columns]:
        return self.lib.one_step(states, inputs)

    def _array(self, struct: str, count: int) -> tuple[object, np.ndarray]:
        """A C array of NAME_<struct>_t and a numpy view of it."""
        lib = self.lib
        cdata = lib.ffi.new(f"{lib.name}_{struct}_t[]", max(count, 1))
        return cdata, np.frombuffer(lib.ffi.buffer(cdata), dtype=lib.dtype(struct))[:count]

    def trace(self, inputs: Columns) -> tuple[Columns, Columns]:
        count = len(inputs["x"])
        c_in, in_view = self._array("input", count)
        for field in in_view.dtype.names:
            in_view[field] = inputs[field]
        c_out, out_view = self._array("output", count)
        c_states, state_view = self._array("state", count + 1)
        getattr(self.lib.lib, f"{self.lib.name}_trace")(c_in, c_out, c_states, count)
        return ({f: out_view[f].copy() for f in out_view.dtype.names},
                {f: state_view[f].copy() for f in state_view.dtype.names})
