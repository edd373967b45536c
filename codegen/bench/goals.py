"""Every goal of the bench in one place: speed (issues 2 and 3) and the cost on the emulated
cores (issue 5). The sections report each figure against its goal, met or not."""

from __future__ import annotations

#: figure: (goal, "at most" or "at least")
GOALS = {"generate_all_s": (5.0, "at most"), "float64_sta_samples_per_s": (1e7, "at least"),
         "reference_sample_steps_per_s_batch256": (1e6, "at least"),
         "generate_q31_s": (10.0, "at most"),
         "integer_model_sample_steps_per_s_batch256": (2e5, "at least")}

#: The q31 speed goals per (estimator, core): instructions per step at most.
CORTEX_INSTRUCTION_GOALS = {("q31", "sta", "m0"): 2000, ("q31", "hosm", "m0"): 2500,
                            ("float32", "sta", "m4"): 550}

#: ... and per core, q31's instructions per step over the generated float32's of the same
#: estimator, measured in the same run, at most: M4F (an FPU) 1.25, M3 (soft float) 1/6.
CORTEX_RATIO_GOALS = {"m4": 1.25, "m3": 1 / 6}

#: Size goals on the M4 (code built with -Os, as firmware built for size is).
CORTEX_SIZE_GOALS = {"code_bytes_os": 3072, "state_bytes": 128, "stack_bytes": 96}
