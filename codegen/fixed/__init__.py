"""Fixed-point arithmetic for the q31 target: formats, rounding, and the kernels that exist
twice, in C (templates/q31/smo_fixed.h.jinja) and in Python (codegen.fixed.kernels), bit for bit."""

from codegen.fixed.formats import QFormat, Rounding

__all__ = ["QFormat", "Rounding"]
