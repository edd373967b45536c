"""The PLC targets' figures in docs/plc.md: lines and variables of each generated block, and
the executor's throughput. `python -m codegen.bench.st_figures [GENERATED]`."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from codegen.config import load_config
from firmware_sim.runners.st_executor import load_block
from firmware_sim.world.scenarios import PAPER_SCENARIOS

TYPES = {"st-lreal": "LREAL", "st-real": "REAL"}
SECTIONS = ("input", "output", "var", "temp", "constant")


def figures(generated: Path, duration: float = 20.0) -> list[dict]:
    """One row per block: its lines, its variables per section, executor steps per second
    on the trapezoid scenario (20 s: 40,000 calls)."""
    inputs = PAPER_SCENARIOS["trapezoid"](load_config(), duration=duration).inputs()
    rows = []
    for target, real_type in TYPES.items():
        for path in sorted((generated / target).glob("*_observer.st")):
            block = load_block(str(path), real_type)
            start = time.perf_counter()
            block.run(inputs)
            seconds = time.perf_counter() - start
            variables = {s: sum(v.section == s for v in block.unit.variables.values())
                         for s in SECTIONS}
            rows.append({"target": target, "block": path.stem,
                         "lines": len(path.read_text().splitlines()), **variables,
                         "steps_per_s": len(inputs["x"]) / seconds})
    return rows


def main(argv: list[str]) -> int:
    generated = Path(argv[0]) if argv else Path("generated")
    print("| target | block | lines | VAR_INPUT | VAR_OUTPUT | VAR | VAR_TEMP | VAR CONSTANT "
          "| executor steps/s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in figures(generated):
        print(f"| {r['target']} | `{r['block']}` | {r['lines']} | "
              + " | ".join(str(r[s]) for s in SECTIONS) + f" | {r['steps_per_s']:.3g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
