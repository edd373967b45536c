"""The estimators' inputs and outputs, and the truth a recording may carry: names, units and
meanings (docs/semantics.md section 9), the one definition that the model, the targets'
headers, the recordings and verify read."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Port:
    """One signal of the interface: its name in every target and file, SI unit, meaning."""

    name: str
    unit: str
    meaning: str


#: The inputs, in struct order.
INPUTS = (Port("x", "m", "piston stroke"),
          Port("p_r", "Pa", "full-side chamber pressure"),
          Port("p_l", "Pa", "rod-side chamber pressure"))
#: The outputs, in struct order.
OUTPUTS = (Port("force", "N", "estimated external load force F"),
           Port("velocity", "m/s", "estimated piston velocity"),
           Port("acceleration", "m/s^2", "acceleration used for the load estimate"),
           Port("friction", "N", "friction force of this step (model driven by the velocity "
                "estimate)"))
#: A recording's time column and the truth columns of a simulated run (or a recording that
#: has them): the load, the piston's velocity and acceleration, and the friction force.
TIME = Port("t", "s", "time of the sample")
TRUTH = (Port("F", "N", "true load force"),
         Port("v", "m/s", "true piston velocity"),
         Port("a", "m/s^2", "true piston acceleration"),
         Port("f", "N", "true friction force"))

INPUT_NAMES = tuple(p.name for p in INPUTS)
OUTPUT_NAMES = tuple(p.name for p in OUTPUTS)
TRUTH_NAMES = tuple(p.name for p in TRUTH)
