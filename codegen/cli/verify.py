"""`smo-codegen verify`: a directory of generated C against the references, on a recording,
a duty cycle or a built-in scenario, on the host or an emulated Cortex-M, and on the machine's
own data with the true load against [accuracy]; exit 0 when equal (and accurate), 1 when
not, 2 on bad input."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from codegen.cli.common import dump_json
from codegen.config import load_config
from codegen.output import check_not_inputs, write_files
from codegen.verify.directory import target_directory
from codegen.verify.recordings import SCENARIOS, recording
from codegen.verify.report import figures, junit, text
from codegen.verify.run import CORES, TARGETS, verify

DESCRIPTION = ("Compile the estimators found in DIR as they are, run them on a recording and "
               "compare: q31 with the integer model, every output, status bit and state word "
               "exactly; float64 and float32 with the float64 reference one step at a time from "
               "its own state, within the per-step tolerance, and against the true load where "
               "the recording has it. On a recording with the true load or a duty cycle, each "
               "estimate is also held to the configuration's [accuracy], reported apart. "
               "First checks that DIR was generated from the configuration. Exit status 0 "
               "when equal and accurate, 1 when not, 2 on bad input.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="FILE",
                   help="TOML configuration the files were generated from (default: built-in)")
    p.add_argument("--generated", metavar="DIR", required=True,
                   help="the output directory of `generate` (DIR/<target>/ is used when it "
                   "exists, else DIR itself)")
    p.add_argument("--target", required=True, choices=TARGETS, help="the C target to check")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--recording", metavar="CSV",
                        help="columns t, x, p_r, p_l and, when known, F, v, a, f (a recording "
                        "of your machine, or codegen.records.recording.save_csv's)")
    source.add_argument("--duty-cycle", metavar="FILE",
                        help="the machine's response to this duty cycle (CSV t, x, F or TOML "
                        "segments), simulated with the configuration's plant, friction and "
                        "sensors, with the exact truth")
    source.add_argument("--scenario", choices=list(SCENARIOS), default="trapezoid",
                        help="a simulated scenario instead (default: trapezoid, 20 s)")
    p.add_argument("--core", choices=CORES, default="host",
                   help="where the C runs: this host, or an emulated Cortex-M0, M3 or M4F on "
                   "QEMU (processor in the loop; default: host)")
    p.add_argument("--junit", metavar="FILE", help="also write the result as JUnit XML")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    start = time.perf_counter()
    directory = target_directory(Path(args.generated), args.target)
    check_not_inputs([args.config, args.recording, *sorted(directory.iterdir())], [args.junit])
    config = load_config(args.config)
    data = recording(config, args.recording, args.scenario, args.duty_cycle)
    machine_data = args.recording is not None or args.duty_cycle is not None
    result = verify(config, Path(args.generated), args.target, data, args.core, machine_data)
    seconds = time.perf_counter() - start
    if args.junit:
        write_files({Path(args.junit): junit(result, seconds)})
    print(dump_json(figures(result, seconds)) if args.json else text(result, seconds))
    return 0 if result.passed else 1
