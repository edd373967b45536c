"""The step program and the pass that builds it from a model."""

from codegen.program.build import build_program
from codegen.program.ir import (
    ProgramFilter,
    ProgramFlag,
    ProgramState,
    Section,
    StepProgram,
    is_boolean,
)

__all__ = [
    "ProgramFilter", "ProgramFlag", "ProgramState", "Section", "StepProgram", "build_program",
    "is_boolean",
]
