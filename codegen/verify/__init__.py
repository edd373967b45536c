"""Equivalence checks a firmware team runs on its own generated files: `smo-codegen verify`
(the generated C against the references, on the host or an emulated Cortex-M) and the
generated C test bench (`generate --testbench`) that needs no Python."""
