"""What a generated estimator is checked against, and how.

q31: the Python integer model (`codegen/fixed/integer_model.py`), every output, status bit
and state word, every sample, exactly. The C runs the recording in closed loop and reports
its state after every step; the integer model takes one step from each of those states (all
samples at once) and must give the same outputs, status and next state. Equal on every
transition and at init means the two closed-loop runs are equal, and it costs one vectorised
step instead of a sample-by-sample Python loop.

float64 and float32: the float64 reference (`codegen/reference/`), one step at a time from
the reference's own state, within `tolerance.per_step_tolerance`; and, where the recording
has the true load, the closed-loop estimate's RMS error against it.

Where the recording has the true load, every check also hands back the C's closed-loop force
estimate, in N, for the figures against the user's requirement (codegen/verify/run.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from codegen.fixed.integer_model import IntegerModel
from codegen.fixed.lower_program import FixedProgram
from codegen.model.blocks import StepModel
from codegen.records.scenario import Scenario
from codegen.reference import run_reference
from codegen.verify.compare import Row, accuracy_row, compare
from codegen.verify.tolerance import LAG_STATE, ULPS, per_step_tolerance

OUTPUT_UNITS = {"force": "N", "velocity": "m/s", "acceleration": "m/s^2", "friction": "N"}
Columns = dict[str, np.ndarray]


class Runner(Protocol):
    """Runs one estimator's generated C (on the host or an emulated core)."""

    def trace(self, inputs: Columns) -> tuple[Columns, Columns]:
        """init with the first sample, step every sample: (outputs [T], states [T + 1]:
        after init, then after each step)."""

    def one_step(self, states: Columns, inputs: Columns) -> tuple[Columns, Columns]:
        """One step from each given state: (outputs [T], next states [T])."""

    def quantize(self, inputs: Columns) -> Columns:
        """The recording's values as the inputs the C takes."""

    def values(self, outputs: Columns) -> Columns:
        """The C's outputs as values (q31 words scaled by their formats)."""


@dataclass(frozen=True)
class Checked:
    """One estimator's rows, and its closed-loop force estimate in N when the data have the
    true load (else None)."""

    rows: list[Row]
    force: np.ndarray | None


@dataclass(frozen=True)
class Q31Reference:
    """The integer model of the q31 lowering of the configuration's estimator."""

    name: str
    fixed: FixedProgram

    def check(self, runner: Runner, data: Scenario) -> Checked:
        words = runner.quantize(data.inputs())
        outputs, states = runner.trace(words)
        model = IntegerModel(self.fixed)
        missing = sorted(set(model.states) - set(states))
        if missing:
            raise RuntimeError(f"{self.name}_state_t has no field(s) {', '.join(missing)} of "
                               "the integer model's state: generator and C disagree")
        index = np.arange(len(data.t))
        first = model.init({n: v[:1] for n, v in words.items()})
        expected_out, expected_next, status = model.step(
            {n: states[n][:-1].astype(np.int64) for n in model.states}, words)
        rows = []
        for field in model.outputs:
            rows.append(compare(self.name, field, "LSB", outputs[field], expected_out[field],
                                0.0, index, data.t, "exact"))
        rows.append(compare(self.name, "status", "bits", outputs["status"] ^ status, 0, 0.0,
                            index, data.t, "exact"))
        for field in model.states:
            actual = states[field]
            expected = np.concatenate([first[field], expected_next[field]])
            # row 0 is the state after init: it belongs to the first sample, as the step after
            rows.append(compare(self.name, f"state {field}", "LSB", actual, expected, 0.0,
                                np.concatenate([[0], index]), data.t, "exact"))
        force = runner.values(outputs)["force"] if data.truth is not None else None
        return Checked(rows, force)


@dataclass(frozen=True)
class FloatReference:
    """The float64 reference of the configuration's estimator, for a float target."""

    name: str
    target: str
    model: StepModel

    def check(self, runner: Runner, data: Scenario) -> Checked:
        inputs = data.inputs()
        ref = run_reference(self.model, inputs, record_states=True)
        states = {n: v[:, 0] for n, v in ref.states.items()}
        expected = {n: v[:, 0] for n, v in ref.outputs.items()}
        allowed = per_step_tolerance(self.target, self.model, inputs, expected, states)
        outputs, after = runner.one_step(states, inputs)
        index = np.arange(len(data.t))
        ulps = f"{ULPS[self.target]:g} ULP of scale"
        limit = f"{ulps} + e's rounding" if self.target == "float32" else ulps
        rows = [compare(self.name, field, OUTPUT_UNITS[field], outputs[field], expected[field],
                        allowed[field], index, data.t, limit) for field in expected]
        rows.append(compare(self.name, "status", "bits", outputs["status"] ^ ref.status[:, 0],
                            0, 0.0, index, data.t, "exact"))
        for field, values in states.items():  # the next state of step k is the state of k + 1
            rows.append(compare(self.name, f"state {field}", "", after[field][:-1], values[1:],
                                allowed[field][:-1], index[:-1], data.t,
                                f"{limit} + |alpha|/tau z's" if field == LAG_STATE else limit))
        if data.truth is None:
            return Checked(rows, None)
        closed, _ = runner.trace(inputs)
        rows.append(accuracy_row(self.name, closed["force"], expected["force"],
                                 data.truth["F"], data.t))
        return Checked(rows, closed["force"])

