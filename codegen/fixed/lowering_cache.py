"""Lowerings shared between processes: a lowering is a pure function of its arguments and
of the generator's source, and its range and error analysis takes seconds per estimator,
so where $SMO_LOWERING_CACHE names a directory, a program lowered again (by any process:
the test suite sets it for its workers and the commands they start) reads the result kept
there. Unset, every lowering is computed. The entries are pickles, which run code when
read: name a directory that only you can write.

An entry is named by a hash of the pickled arguments (`key_bytes`), of the Python, sympy,
numpy and scipy versions and of every Python source of the `codegen` package, so that no
change of the generator reads a result it did not compute. A lowering that raises is not
kept; an entry is written whole or not at all, and one that cannot be read is computed
again. Each caller gets objects of its own (unpickled), since a FixedProgram is mutable.
"""

from __future__ import annotations

import functools
import hashlib
import io
import os
import pickle
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np
import scipy
import sympy as sp

#: The environment variable naming the shared directory.
CACHE_VARIABLE = "SMO_LOWERING_CACHE"

Result = TypeVar("Result")


@functools.cache
def source_digest() -> str:
    """A hash of every Python source of the codegen package and of the versions of what the
    lowering computes with."""
    root = Path(__file__).resolve().parents[1]
    versions = f"{sys.version}|{sp.__version__}|{np.__version__}|{scipy.__version__}"
    digest = hashlib.sha256(versions.encode())
    for path in sorted(root.rglob("*.py")):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


def reused(compute: Callable[..., Result], *arguments: object) -> Result:
    """compute(*arguments), read from the shared directory when an equal call kept it."""
    value = os.environ.get(CACHE_VARIABLE)
    if not value:
        return compute(*arguments)
    return kept(Path(value), (source_digest(), arguments), lambda: compute(*arguments))


class _UnsharedPickler(pickle._Pickler):
    """pickle's own (Python) pickler with its memo left empty: every object is written out in
    full wherever it occurs. (The C pickler's fast mode, meant for this, fails on deeply
    nested expressions with a KeyError.) `memoize` is the hook every save method calls; were
    a later Python to bypass it, tests/fixed/test_lowering_cache.py's shared-entry test fails."""

    def memoize(self, obj: object) -> None:
        pass


def key_bytes(key: object) -> bytes:
    """The pickle of `key` without pickle's memo, so that which parts of a key are one object
    does not change its bytes: two builds of one program share different objects, depending
    on what sympy's caches held while they were built. Keys built alike in one process give
    equal bytes; a set of several elements is written in hash order, which another process
    may not share (a miss, not a wrong hit). A key that refers to itself, or is nested a few
    hundred levels deep (each level takes several frames of the recursion limit), raises
    RecursionError."""
    out = io.BytesIO()
    _UnsharedPickler(out, protocol=pickle.HIGHEST_PROTOCOL).dump(key)
    return out.getvalue()


def kept(directory: Path, key: object, compute: Callable[[], Result],
         largest: int | None = None) -> Result:
    """compute(), or the result kept in `directory` under the pickle of `key` (a fresh copy).
    A key or result that cannot be pickled, or a result larger than `largest` bytes, is not
    kept; an unreadable entry is computed again and replaced."""
    try:
        pickled = key_bytes(key)
    except (pickle.PicklingError, TypeError, AttributeError, RecursionError):
        return compute()
    entry = directory / f"{hashlib.sha256(pickled).hexdigest()}.pickle"
    try:
        return pickle.loads(entry.read_bytes())
    except Exception:  # not kept yet, or cut short or corrupt: computed (again) and kept
        pass
    result = compute()
    try:
        data = pickle.dumps(result, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError, RecursionError):
        return result
    if largest is not None and len(data) > largest:
        return result
    part: str | None = None
    try:
        directory.mkdir(parents=True, exist_ok=True)
        handle, part = tempfile.mkstemp(dir=directory, prefix=".", suffix=".part")
        with os.fdopen(handle, "wb") as out:
            out.write(data)
        os.replace(part, entry)
        part = None
    except OSError:
        pass  # a directory that cannot be written only costs the reuse
    finally:
        if part is not None:  # not renamed into place (an error, or an interrupt)
            Path(part).unlink(missing_ok=True)
    return result
