"""The Jinja environment for the templates, found the same way in a checkout and an install."""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path

import jinja2

from codegen import quoting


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
    """The templates' environment; text from outside goes through the filter of its file's
    language (codegen/quoting.py)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(templates_dir()),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters.update(c_comment=quoting.c_comment, cmake_comment=quoting.cmake_comment,
                       xml_text=quoting.xml_text, cdata=quoting.xml_cdata)
    return env


def render(template: str, **context: object) -> str:
    return environment().get_template(template).render(**context)
