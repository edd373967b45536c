"""The simulated world: machines, sensors and duty cycles with exact ground truth."""
