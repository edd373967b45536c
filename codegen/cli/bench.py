"""`smo-codegen bench`: speed and accuracy figures of smo-codegen (the numbers docs/ quotes).

    smo-codegen bench [--quick | --variants | --design | --section NAME] [--json] [--out FILE]
                      [--markdown FILE]

`--section NAME` measures one section alone; `--markdown FILE` writes what was measured as
the Markdown page docs/results/NAME.md is (codegen/bench/markdown.py), the commit measured
in its header, so that no figure of docs/ is pasted by hand.

The estimators are generated from the configuration into a temporary directory and compiled
there, so the figures are of exactly what `generate` writes.

Speed: `generate --target all` wall time; the float64 and float32 estimators through cffi
(NAME_run alone, samples/s); the batched float64 reference (sample-steps/s at batch 256).
Accuracy: RMS, bias, max and 99th percentile of F_hat - F against the simulated truth on the
paper scenarios (20 s), for the reference and the generated float64 and float32 C, with the
RMS split into standstill (true v == 0) and motion faster than 2 cm/s.
q31 formats: per estimator, output and state, the format and LSB under the ranges derived
from the envelope against those of the earlier simulated rule, and the bits given up.
q31: `generate --target q31` wall time (range analysis included), the Python integer model
(sample-steps/s at batch 256), the q31 C through cffi, and the operations of one step.
Faults: per sensor fault of firmware_sim/world/faults.py, the status bits, largest estimate
and recovery time. Cortex-M: per target, estimator and core, the figures of
firmware_sim/runners/cortex_m.py. RISC-V: per estimator, q31 on RV32IMC
(firmware_sim/runners/riscv.py): instructions per step, code.
Envelope: per estimator (STA, HOSM N = 3, 4, 5) and plant (paper, heavy), on the scenarios of
firmware_sim/world/envelope_scenarios.py with their own configurations (not --config): RMS of
F_hat - F for the float64 reference and the q31 integer model, their ratio, the samples with
STATE_SATURATED, and per state the float64 hull's magnitude over the q31 range's.
Variants (issue 14; alone with --variants): `standstill`, every standstill rule against the
paper's friction machine, RMS by holding, moving and reversing samples of the scenarios of
firmware_sim/world/standstill_scenarios.py and the paper's; `standstill_unseen`, "hold" on runs
no rule was tuned on (a hard stop from 0.8 m/s, 500 Hz, 5 kHz, a 40 kg mass);
`standstill_sensors`, the paper's semantics and "hold" on stroke sensors of 12 to 18 bits
with matching noise on examples/press (not --config; its duty cycle, long holds and the
creep at twice the band: RMS, its share of the peak, holding and moving); `hosm_filter`,
HOSM with eq. (29)
against "inertia" and STA, and the pressure low-pass on noisier pressure sensors;
`variants_q31`, each variant's q31 integer model against its float64 (firmware_sim/
variants_check.py).
Design (alone with --design): `press_design`, the design tune --duty-cycle writes per stroke
sensor grade on the press of examples/press, judged on its second job (codegen/bench/
press_design.py), and tune's wall time on the press's 58.8 s cycle.
Goals: generate all < 5 s, float64 STA >= 1e7 samples/s, reference >= 1e6 at batch 256
(issue 2); generate q31 < 10 s, integer model >= 2e5 at batch 256 (issue 3); instructions
per step, code, state and stack on the cores (issue 5), each reported met or not.
"""

from __future__ import annotations

import argparse
import shlex
import tempfile
from pathlib import Path

from codegen.bench.markdown import markdown_page
from codegen.bench.press_design import press_design
from codegen.bench.suite import SECTIONS, measure, section, variants
from codegen.cli.common import dump_json
from codegen.config import load_config
from codegen.output import check_not_inputs, check_writable, write_files
from codegen.pipeline import TARGETS, generate
from firmware_sim.world.scenarios import st_bench_scenario

DESCRIPTION = ("Measure speed (generate, the compiled estimators, the batched reference, the "
               "q31 integer model), accuracy against the simulated truth, equivalence of the "
               "targets, the q31 error budget, the sensor faults, q31 on the envelope "
               "scenarios, and the cost on emulated "
               "Cortex-M4F, M3 and M0 cores (instructions per step, code, state, stack, linked "
               "routines) and of q31 on RV32IMC; print them, or JSON with --json. --quick: "
               "speed only.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="TOML configuration (default: the built-in paper parameters)")
    p.add_argument("--quick", action="store_true",
                   help="one repeat each, speed only (no accuracy, equivalence, budget, faults, "
                   "Cortex-M or envelope)")
    p.add_argument("--variants", action="store_true",
                   help="only the figures of the standstill and HOSM filter variants "
                   "(sections standstill, standstill_unseen, standstill_sensors, "
                   "hosm_filter, variants_q31)")
    p.add_argument("--design", action="store_true",
                   help="only section press_design: tune --duty-cycle's design per stroke "
                   "sensor grade on the press of examples/press, judged on its second job, "
                   "float64 and q31, and tune's wall time")
    p.add_argument("--section", metavar="NAME", choices=sorted(SECTIONS),
                   help="only this section: " + ", ".join(sorted(SECTIONS)))
    p.add_argument("--json", action="store_true", help="print the figures as JSON")
    p.add_argument("--out", metavar="FILE", help="also write the JSON to FILE")
    p.add_argument("--markdown", metavar="FILE",
                   help="also write the figures as a Markdown page (docs/results/NAME.md), "
                   "with the commit measured in its header")


def _lines(prefix: str, value: object) -> list[str]:
    if isinstance(value, dict):
        return [line for key, inner in value.items()
                for line in _lines(f"{prefix}/{key}" if prefix else str(key), inner)]
    shown = f"{value:.4g}" if isinstance(value, float) else str(value)
    return [f"{prefix}: {shown}"]


def run(args: argparse.Namespace) -> int:
    config = load_config(args.config)
    outputs = [Path(f) for f in (args.out, args.markdown) if f]
    if outputs:
        check_not_inputs([args.config], [str(f) for f in outputs])
        check_writable(outputs)  # now, not after the whole bench
    if args.section:
        report = section(config, args.config, args.section)
    elif args.variants:
        report = variants(config)
    elif args.design:
        report = {"press_design": press_design()}
    else:
        with tempfile.TemporaryDirectory() as work:
            generated = Path(work)
            generate(config, generated, list(TARGETS), st_bench=st_bench_scenario(config))
            report = measure(config, args.config, generated, args.quick)
    text = dump_json(report)
    files = {Path(args.out): text + "\n"} if args.out else {}
    if args.markdown:
        files[Path(args.markdown)] = markdown_page(report, bench_command(args), args.config)
    if files:
        write_files(files)
    print(text if args.json else "\n".join(_lines("", report)))
    return 0


def bench_command(args: argparse.Namespace) -> str:
    """The command line that measured the page, as its header says it."""
    words = ["smo-codegen", "bench"]
    for flag in ("quick", "variants", "design"):
        if getattr(args, flag):
            words.append(f"--{flag}")
    for option in ("config", "section", "markdown"):
        if getattr(args, option):
            words += [f"--{option}", getattr(args, option)]
    return shlex.join(words)
