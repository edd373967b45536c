"""`generate` (also `smo-codegen generate` and `python -m codegen`): the code generator."""

from __future__ import annotations

import argparse
import sys

from codegen.cli.common import report_errors
from codegen.config import load_config
from codegen.errors import UserError
from codegen.fixed.analysis import force_envelope, simulated_hulls
from codegen.fixed.explain import explain
from codegen.generate import ESTIMATORS, TARGETS, fixed_programs, generate
from codegen.model.estimators import build_models
from codegen.program import build_program

SUMMARY = "generate the C code of the estimators (the same as `generate`)"
DESCRIPTION = ("Generate C99 code for the sliding-mode load-force estimators of Ruderman, "
               "Fridman and Pasolli (2019) into OUT/<target>/. The same configuration always "
               "gives byte-identical files; a failure leaves the previous output intact.")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--target", required=True, choices=[*TARGETS, "all"],
                   help="C target: float64 (double), float32 (float), q31 (int32 fixed "
                   "point, no floating point, no libm), or all of them")
    p.add_argument("--config", metavar="FILE",
                   help="TOML configuration file (default: the built-in paper parameters)")
    p.add_argument("--out", metavar="DIR", default="generated",
                   help="output directory; files go to DIR/<target>/ (default: ./generated)")
    p.add_argument("--estimator", choices=[*ESTIMATORS, "all"], default="all",
                   help="which estimator: sta (super-twisting), hosm (higher-order) or all "
                   "(default: all)")
    p.add_argument("--explain", action="store_true",
                   help="with a q31 target: print each signal's range, format (s32.f: value = "
                   "integer / 2^f), LSB and the source of its range, and the step's operations")


def run(args: argparse.Namespace) -> int:
    targets = list(TARGETS) if args.target == "all" else [args.target]
    if args.explain and "q31" not in targets:
        raise UserError("--explain describes the q31 formats: use it with --target q31 or all")
    config = load_config(args.config)
    written = generate(config, args.out, targets, args.estimator)
    if args.explain:
        models = build_models(config, args.estimator)
        programs = [build_program(m) for m in models]
        print("\n\n".join(
            explain(f, simulated_hulls(config, m), force_envelope(config, p))
            for m, p, f in zip(models, programs, fixed_programs(config, programs), strict=True)))
    print(f"generate: {len(written)} file(s) written, the rest unchanged, in {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="generate", description=DESCRIPTION)
    add_arguments(parser)
    args = parser.parse_args(argv)
    return report_errors("generate", run, args)


if __name__ == "__main__":
    sys.exit(main())
