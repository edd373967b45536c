"""`smo-codegen`: the generator and its design tools as subcommands.

    smo-codegen generate ...   the C code (the same as the `generate` command)
    smo-codegen tune ...       gains, chattering frequency, low-pass and L from the paper
    smo-codegen simulate ...   an estimator on a scenario or recording: metrics and plots
    smo-codegen bench ...      speed, size and accuracy figures
    smo-codegen verify ...     generated C against the references, on the host or a Cortex-M
"""

from __future__ import annotations

import argparse
import sys

from codegen.cli import bench, generate, simulate, tune, verify
from codegen.cli.common import Parser, report_errors

COMMANDS = {"generate": generate, "tune": tune, "simulate": simulate, "bench": bench,
            "verify": verify}


def parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="smo-codegen",
        description="Sliding-mode load-force estimators for hydraulic cylinders (Ruderman, "
        "Fridman, Pasolli 2019): generate C, tune the parameters, simulate, benchmark.")
    commands = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, module in COMMANDS.items():
        sub = commands.add_parser(name, help=module.SUMMARY,
                                  description=module.DESCRIPTION)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    return report_errors(f"smo-codegen {args.command}", args.run, args)


if __name__ == "__main__":
    sys.exit(main())
