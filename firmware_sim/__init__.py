"""What the generated firmware runs in and on: the simulated world (`world/`: scenarios with
ground truth, faults, sensors) and the runners of generated code (`runners/`: the cffi harness,
native builds, emulated cores, the Structured Text executor)."""
