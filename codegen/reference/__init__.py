"""The float64 reference: the model evaluated directly with numpy, batched."""

from codegen.reference.float64 import ReferenceResult, run_reference, run_variants

__all__ = ["ReferenceResult", "run_reference", "run_variants"]
