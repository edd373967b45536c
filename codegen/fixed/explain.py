"""`generate --target q31 --explain`: the format of every signal and where its range came
from, and the operations of one lowered step."""

from __future__ import annotations

from codegen.fixed.lower import FixedProgram, Signal


def _row(kind: str, signal: Signal) -> str:
    interval = f"[{signal.interval.low:.6g}, {signal.interval.high:.6g}]"
    return (f"  {kind:<11} {signal.name:<14} {interval:<32} {signal.fmt!s:<8} "
            f"{signal.fmt.lsb:<10.3g} {signal.source}")


def explain(fixed: FixedProgram) -> str:
    lines = [f"{fixed.name}: q31, every right shift rounds {fixed.rounding.value}",
             f"  {'kind':<11} {'signal':<14} {'range':<32} {'format':<8} {'LSB':<10} source"]
    for kind, group in (("input", fixed.inputs), ("state", fixed.states),
                        ("output", fixed.outputs), ("temporary", fixed.temporaries)):
        lines += [_row(kind, signal) for signal in group]
    counts = fixed.op_count()
    lines.append(f"  one step: {len(fixed.step_ops)} operations: "
                 + ", ".join(f"{kind} {n}" for kind, n in sorted(counts.items())))
    lines.append("  status bits: " + ", ".join(f"{name} = 0x{1 << bit:X}"
                                               for name, bit, _ in fixed.flags))
    return "\n".join(lines)
