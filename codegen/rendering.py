"""The Jinja environment for the templates, found the same way in a checkout and an install."""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path

import jinja2


def templates_dir() -> Path:
    """The `codegen.templates` package data of an install, or templates/ of a checkout."""
    try:
        spec = importlib.util.find_spec("codegen.templates")
    except ModuleNotFoundError:
        spec = None
    if spec is not None and spec.submodule_search_locations:
        return Path(next(iter(spec.submodule_search_locations)))
    return Path(__file__).resolve().parent.parent / "templates"


@cache
def environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(templates_dir()),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def render(template: str, **context: object) -> str:
    return environment().get_template(template).render(**context)
