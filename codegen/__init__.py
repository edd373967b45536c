"""smo-codegen: C99 code for sliding-mode load-force observers of hydraulic cylinders.

The public API: `load_config`, the model builders in `codegen.model`, `build_program`, and
`generate` (render and write one or more targets).
"""

__version__ = "0.1.0"
