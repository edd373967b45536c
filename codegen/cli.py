"""`generate`: the command line of the code generator (also `python -m codegen`)."""

from __future__ import annotations

import argparse
import sys

from codegen.config import load_config
from codegen.errors import UserError
from codegen.fixed.explain import explain
from codegen.generate import ESTIMATORS, TARGETS, fixed_programs, generate
from codegen.model.estimators import build_models
from codegen.program import build_program


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="generate",
        description="Generate C99 code for the sliding-mode load-force estimators of "
        "Ruderman, Fridman and Pasolli (2019) into OUT/<target>/. The same configuration "
        "always gives byte-identical files; a failure leaves the previous output intact.",
    )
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
    return p


def main(argv: list[str] | None = None) -> int:
    p = parser()
    args = p.parse_args(argv)
    targets = list(TARGETS) if args.target == "all" else [args.target]
    if args.explain and "q31" not in targets:
        p.error("--explain describes the q31 formats: use it with --target q31 or all")
    try:
        config = load_config(args.config)
        written = generate(config, args.out, targets, args.estimator)
        if args.explain:
            models = build_models(config, args.estimator)
            programs = [build_program(m) for m in models]
            print("\n\n".join(explain(f) for f in fixed_programs(config, models, programs)))
    except UserError as err:
        print(f"generate: error: {err}", file=sys.stderr)
        return 2
    print(f"generate: {len(written)} file(s) written, the rest unchanged, in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
