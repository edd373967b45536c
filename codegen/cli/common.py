"""What every command shares: one error message and exit status 2 for bad input, JSON and
text output of figures, and a progress bar only on a terminal."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import sys
from collections.abc import Callable, Iterator
from functools import cached_property
from typing import TYPE_CHECKING, Any, NoReturn

from codegen.errors import UserError

if TYPE_CHECKING:
    from tqdm import tqdm

_INVALID_CHOICE = re.compile(r"argument (\S+): invalid choice: '(.*)' \(choose from (.*)\)$",
                             re.DOTALL)
_INVALID_VALUE = re.compile(r"argument (\S+): invalid (\w+) value: '(.*)'$", re.DOTALL)


class Parser(argparse.ArgumentParser):
    """Every command's parser (subcommands inherit it): a bad option is one line on stderr
    naming the option, what was given and what is allowed, and exit status 2, as for any
    other bad input; argparse's own usage block would be several lines."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {option_error(message)}\n")


def option_error(message: str) -> str:
    """argparse's message as "--option given: allowed ..." on one line."""
    choice = _INVALID_CHOICE.match(message)
    value = _INVALID_VALUE.match(message)
    if choice:
        option, given, allowed = choice.groups()
        allowed = allowed.replace("'", "")  # Python 3.11 quotes each choice
        message = f"{option} {given}: allowed {allowed}"
    elif value:
        option, kind, given = value.groups()
        message = f"{option} {given}: allowed {'an integer' if kind == 'int' else 'a number'}"
    return " ".join(message.removeprefix("argument ").split())


def report_errors(command: str, run: Callable[[argparse.Namespace], int],
                  args: argparse.Namespace) -> int:
    """Run a command; a UserError becomes one line on stderr and exit status 2."""
    try:
        return run(args)
    except UserError as err:
        print(f"{command}: error: {err}", file=sys.stderr)
        return 2


class LazyChoices:
    """An option's allowed values, read from `module.name` (its keys, for a dict) only when
    argparse checks a given value or prints the help: a command that does not use the option
    does not import the module. Give the option a `metavar`, since argparse reads the choices
    of one without it as soon as it is added; "%(choices)s" in its help lists them."""

    def __init__(self, module: str, name: str) -> None:
        self._module, self._name = module, name

    @cached_property
    def _values(self) -> tuple[str, ...]:
        return tuple(getattr(importlib.import_module(self._module), self._name))

    def __contains__(self, value: object) -> bool:
        return value in self._values

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)


def plain(value: Any) -> Any:
    """Numbers, arrays and tuples as JSON-ready Python values (non-finite as null)."""
    import numpy as np  # here, so that a command's start (and --help) does not load numpy

    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple | np.ndarray):
        return [plain(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dump_json(figures: dict[str, Any]) -> str:
    return json.dumps(plain(figures), indent=2, sort_keys=True)


def progress_bar(total: int, description: str) -> tqdm:
    """A bar on stderr when it is a terminal; silent otherwise (CI logs, pipes)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit="L", disable=not sys.stderr.isatty(),
                leave=False)
