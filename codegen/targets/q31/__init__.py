"""The q31 C target: backend (the lowered program as C) and the kernel header smo_fixed.h."""
