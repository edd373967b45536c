"""Render every selected estimator for every selected target, then write them all at once."""

from __future__ import annotations

from pathlib import Path

from codegen.backends.c_float import FLOAT_TYPES, render_float_target
from codegen.config import Config
from codegen.model.estimators import build_models
from codegen.model.friction import FrictionLaw
from codegen.output import write_files
from codegen.program import build_program

TARGETS = tuple(FLOAT_TYPES)
ESTIMATORS = ("sta", "hosm")


def render_all(config: Config, targets: list[str], estimator: str = "all",
               friction: FrictionLaw | None = None) -> dict[Path, str]:
    """{relative path: text} of `<target>/<name>.{h,c}` for the selection, nothing written."""
    programs = [build_program(m) for m in build_models(config, estimator, friction)]
    files: dict[Path, str] = {}
    for target in targets:
        for program in programs:
            for name, text in render_float_target(program, config, target).items():
                files[Path(target) / name] = text
    return files


def generate(config: Config, out_dir: str | Path, targets: list[str], estimator: str = "all",
             friction: FrictionLaw | None = None) -> list[Path]:
    """Render, then write into out_dir atomically; returns the files that changed."""
    files = render_all(config, targets, estimator, friction)
    out = Path(out_dir)
    return write_files({out / rel: text for rel, text in files.items()})
