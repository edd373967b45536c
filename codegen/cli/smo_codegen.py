"""`smo-codegen`: the generator and its design tools as subcommands.

    smo-codegen generate ...   the C code (the same as the `generate` command)
    smo-codegen tune ...       gains, chattering frequency, low-pass and L from the paper
    smo-codegen simulate ...   an estimator on a scenario or recording: metrics and plots
    smo-codegen bench ...      speed, size and accuracy figures
    smo-codegen verify ...     generated C against the references, on the host or a Cortex-M
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys

from codegen.cli.common import Parser, report_errors

#: Each subcommand's one-line summary; its module codegen.cli.NAME has the rest
#: (DESCRIPTION, add_arguments, run) and is imported only when that subcommand runs.
COMMANDS = {
    "generate": "generate the C code of the estimators (the same as `generate`)",
    "tune": "derive gains, chattering frequency, low-pass and L by the paper's procedure",
    "simulate": "run an estimator on a scenario or recording: metrics and plots",
    "bench": "measure speed, accuracy and equivalence figures",
    "verify": "check generated C against the references on a recording (exit 0, 1 or 2)",
}


def parser(command: str | None = None) -> argparse.ArgumentParser:
    """Every subcommand, with its options and run only for `command`: a command imports its
    own module alone (whose imports are what it needs), and --help imports none."""
    p = Parser(
        prog="smo-codegen",
        description="Sliding-mode load-force estimators for hydraulic cylinders (Ruderman, "
        "Fridman, Pasolli 2019): generate C, tune the parameters, simulate, benchmark.")
    commands = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, summary in COMMANDS.items():
        if name != command:
            commands.add_parser(name, help=summary)
            continue
        module = importlib.import_module(f"codegen.cli.{name}")
        sub = commands.add_parser(name, help=summary, description=module.DESCRIPTION)
        module.add_arguments(sub)
        sub.set_defaults(run=module.run)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    # smo-codegen itself takes no option with a value, so its first word is the command.
    command = next((word for word in argv if not word.startswith("-")), None)
    try:  # the command's module and its libraries take seconds to import: Ctrl-C then
        args = parser(command).parse_args(argv)
    except KeyboardInterrupt:
        name = f"smo-codegen {command}" if command in COMMANDS else "smo-codegen"
        print(f"{name}: interrupted by SIGINT before it started; nothing was written",
              file=sys.stderr)
        return 128 + signal.SIGINT
    return report_errors(f"smo-codegen {args.command}", args.run, args)


if __name__ == "__main__":
    sys.exit(main())
