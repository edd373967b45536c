"""The float32 and float64 C targets: printer (codegen.program to C) and backend (files)."""
