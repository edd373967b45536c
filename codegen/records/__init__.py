"""The record types every layer shares: a sampled scenario or recording (inputs and, when
known, the truth) and a duty cycle (the motion and load a machine goes through)."""
