"""The IEC 61131-3 Structured Text targets (LREAL, REAL): printer and backend (.st, .xml)."""
