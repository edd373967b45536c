"""What every command shares: one error message and exit status 2 for bad input, one line
and exit status 128 + N for an interrupt by signal N, JSON and text output of figures, and a
progress bar only on a terminal."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cached_property
from types import FrameType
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
    """Run a command; a UserError becomes one line on stderr and exit status 2, an
    interrupt (Ctrl-C, SIGTERM, SIGHUP) one line and 128 + the signal's number. Files are
    written by codegen.output.write_files, which finishes or undoes a write before an
    interrupt stops the command, so the line can say that none is half-written."""
    try:
        with _signals_as_interrupts():
            return run(args)
    except UserError as err:
        print(f"{command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as stop:
        number = stop.signal if isinstance(stop, Interrupted) else signal.SIGINT
        print(f"{command}: interrupted by {signal.Signals(number).name}; every output "
              "file is as it was or completely written", file=sys.stderr)
        return 128 + number


class Interrupted(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised as Ctrl-C's KeyboardInterrupt is, with its number."""

    def __init__(self, number: int) -> None:
        super().__init__(number)
        self.signal = number


def _interrupt(number: int, frame: FrameType | None) -> None:
    raise Interrupted(number)


@contextmanager
def _signals_as_interrupts() -> Iterator[None]:
    """SIGTERM and SIGHUP raise Interrupted while a command runs (unless ignored), so that
    they stop it the way Ctrl-C does; the previous handlers come back afterwards."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for name in ("SIGTERM", "SIGHUP"):
            number = getattr(signal, name, None)
            if number is not None and signal.getsignal(number) == signal.SIG_DFL:
                previous[number] = signal.signal(number, _interrupt)
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)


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


def progress_bar(total: int, description: str, unit: str) -> tqdm:
    """A bar on stderr when it is a terminal; silent otherwise (CI logs, pipes)."""
    from tqdm import tqdm

    return tqdm(total=total, desc=description, unit=unit, disable=not sys.stderr.isatty(),
                leave=False)
