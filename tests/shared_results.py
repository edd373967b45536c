"""Results of costly pure functions, computed once per test run and shared by every pytest-xdist
worker: kept by a hash of the pickled arguments in a directory of the run's temporary base, and
handed out as fresh unpickled copies, so that no test sees what another did to its result.

Only for functions whose result depends on the pickled arguments alone. A call whose arguments
cannot be pickled, or that raises, is computed as usual and nothing is kept. The directory is
the run's own, so nothing outlives the run and a change of the code is never answered by an
older result."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import ModuleType

import pytest

from codegen.fixed.lowering_cache import kept

#: A result whose pickle is larger is computed again rather than kept (the design searches'
#: batches of runs).
LARGEST = 64 << 20


def run_directory(factory: pytest.TempPathFactory, name: str) -> Path:
    """`name` in the base temporary directory of this run, the same for every xdist worker
    (each worker's own base is a directory of it)."""
    base = factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent
    directory = base / name
    directory.mkdir(exist_ok=True)
    return directory


def shared(function: Callable, directory: Path) -> Callable:
    """`function`, each result kept in `directory` by its arguments and returned as a copy
    (codegen/fixed/lowering_cache.py's `kept`, the lowerings' own mechanism)."""
    name = f"{function.__module__}.{function.__qualname__}"

    def call(*args: object, **kwargs: object) -> object:
        return kept(directory, (name, args, sorted(kwargs.items())),
                    lambda: function(*args, **kwargs), LARGEST)

    call.__wrapped__ = function  # type: ignore[attr-defined]
    return call


def binding_modules(function: Callable, prefixes: tuple[str, ...]) -> Iterator[ModuleType]:
    """The loaded modules under `prefixes` that hold `function` under its own name (a
    `from ... import` binds it in each importer)."""
    for name, module in list(sys.modules.items()):
        if name.startswith(prefixes) and getattr(module, function.__name__, None) is function:
            yield module
