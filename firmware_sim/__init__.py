"""The simulated world the generated firmware runs in: scenarios with ground truth, CSV
recordings, and the cffi harness that runs generated C over numpy arrays."""
