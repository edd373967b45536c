"""Runners of generated code: the cffi harness, native builds, the emulated cores (bare metal,
Cortex-M, RISC-V, AVR, processor in the loop) and the Structured Text executor."""
