"""Files in and out. Writing all or nothing (generated code, plots, tables, a tuned
configuration): a failure or an interrupt leaves the previous output as it was, and no
temporary behind; no output may be one of the command's inputs. Reading only regular files,
so that a FIFO or a device cannot block a command or feed it without end."""

from __future__ import annotations

import os
import re
import signal
import stat
import threading
from collections.abc import Callable, Sequence
from contextlib import suppress
from functools import partial
from pathlib import Path
from types import FrameType, TracebackType
from typing import TextIO

from codegen.errors import UserError

#: The signals that would stop a run between two renames; held while files are replaced.
HELD_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))
#: The temporaries and backups write_files makes beside a file: .NAME.tmp-PID, .NAME.old-PID
_OWN_TEMPORARY = re.compile(r"\.(?P<name>.+)\.(?P<kind>tmp|old)-(?P<pid>[0-9]+)")


def open_regular(path: Path, label: str, encoding: str = "utf-8",
                 newline: str | None = None) -> TextIO:
    """`path` opened as text, refused (one UserError naming `label`) when it is not a
    regular file. Opened without blocking and checked on the open file, so that a FIFO
    with no writer is refused at once and nothing can be swapped in between."""
    try:
        descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as err:
        raise UserError(f"cannot read {label} {path}: {err.strerror}") from None
    mode = os.fstat(descriptor).st_mode
    if not stat.S_ISREG(mode):
        os.close(descriptor)
        kind = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
                else "not a regular file")
        raise UserError(f"cannot read {label} {path}: it is {kind}; a regular file is needed")
    return open(descriptor, encoding=encoding, newline=newline)


def check_not_inputs(inputs: Sequence[str | Path | None],
                     outputs: Sequence[str | Path | None]) -> None:
    """Refuse an output that is one of the inputs, or two outputs that are one file.

    "The same file" is the same device and inode (so through symlinks and hard links too)
    for files that exist, the same resolved path for those that do not yet. Entries that
    are None (an option not given) are skipped. Every command calls this before its work
    with all the files it reads and all it writes.
    """
    seen: dict[tuple[int, int] | str, str] = {}
    for given in inputs:
        if given is not None and (found := _identity(Path(given))) is not None:
            seen.setdefault(found, f"the input {given}")
    for given in outputs:
        if given is None:
            continue
        identity = _identity(Path(given))
        key = os.path.realpath(given) if identity is None else identity
        if key in seen:
            raise UserError(f"cannot write {given}: it is {seen[key]} (the same file); "
                            "give another output path; nothing was changed")
        seen[key] = f"already the output {given}"


def _identity(path: Path) -> tuple[int, int] | None:
    try:
        status = path.stat()
    except (OSError, ValueError):
        return None
    return status.st_dev, status.st_ino


def check_writable(paths: list[Path]) -> None:
    """Refuse, before any work, a target that is not a regular file or sits below a file.

    Commands that compute for long (`bench`) call this first, so that a bad `--out` is
    reported at once, not after the run; `write_files` calls it again.
    """
    for path in paths:
        try:
            mode = path.lstat().st_mode
        except FileNotFoundError:
            mode = None
        except OSError as err:
            raise _refusal(path, err) from None
        if mode is not None and stat.S_ISLNK(mode):
            # the write renames a temporary into place: it would replace the link itself
            raise UserError(f"cannot write {path}: it is a symbolic link (to "
                            f"{os.readlink(path)}); give the file it points to or a new "
                            "path; nothing was changed")
        if mode is not None and not stat.S_ISREG(mode):
            kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file"
            raise UserError(f"cannot write {path}: it is {kind}; give a file path; nothing "
                            "was changed")
        for parent in path.parents:
            if parent.exists():
                if not parent.is_dir():
                    raise UserError(f"cannot write files to {parent}: Not a directory; "
                                    "nothing was changed")
                break


def write_files(files: dict[Path, str | bytes]) -> list[Path]:
    """Write every file through a temporary beside it, then rename them all into place.

    Files whose content is unchanged are not touched. Returns the paths actually written.
    Either every changed file is replaced or none is: an existing file is first moved to a
    backup beside it, and any failure puts every backup back, removes every temporary and
    the directories made for them, and raises one UserError. SIGINT, SIGTERM and SIGHUP are
    held meanwhile: one that comes while temporaries are written undoes them, one that comes
    during the renames waits for the last; either is then acted on as it would have been.
    Temporaries that a killed run left in these directories are cleaned up first.
    """
    with _HeldSignals() as held:
        _clean_up_after_dead_runs({path.parent for path in files})
        changed = {p: text for p, text in files.items() if not _same_content(p, text)}
        check_writable(list(changed))
        made_dirs: list[Path] = []
        temporaries: dict[Path, Path] = {}
        backups: dict[Path, Path] = {}
        placed: list[Path] = []
        stopped = False
        try:
            for path, text in changed.items():
                _stop_if_signalled(held)
                _make_parents(path.parent, made_dirs)
                temp = _beside(path, "tmp")
                with open(temp, "wb") as handle:
                    temporaries[path] = temp  # it exists from here on
                    handle.write(text if isinstance(text, bytes) else text.encode("utf-8"))
            _stop_if_signalled(held)  # the last moment at which nothing is replaced yet
            for path in changed:
                if path.exists():
                    backup = _beside(path, "old")
                    os.replace(path, backup)
                    backups[path] = backup
            for path, temp in temporaries.items():
                os.replace(temp, path)
                placed.append(path)
        except _SignalledError:
            _roll_back(placed, backups, temporaries, made_dirs)
            stopped = True
        except OSError as err:
            _roll_back(placed, backups, temporaries, made_dirs)
            raise _refusal(Path(err.filename) if err.filename else None, err) from None
        for backup in backups.values():
            backup.unlink(missing_ok=True)
    if stopped:  # the signal's handler did not end the run: say that nothing was written
        raise UserError(f"interrupted by {signal.Signals(held.pending[0]).name} while "
                        "writing; nothing was changed")
    return list(changed)


class _SignalledError(Exception):
    """A held signal came before the first rename."""


def _stop_if_signalled(held: _HeldSignals) -> None:
    if held.pending:
        raise _SignalledError


class _HeldSignals:
    """While entered, SIGINT, SIGTERM and SIGHUP are recorded instead of acted on (unless
    ignored); on exit the previous handlers come back and each recorded signal is raised
    again, so that a Ctrl-C still stops the command, after the files are consistent.
    `pending` lists the signals recorded so far. Only the main thread can hold signals;
    elsewhere nothing is held."""

    def __init__(self) -> None:
        self.pending: list[int] = []
        self._previous: dict[int, signal.Handlers | object] = {}

    def __enter__(self) -> _HeldSignals:
        if threading.current_thread() is not threading.main_thread():
            return self
        try:
            for number in HELD_SIGNALS:
                previous = signal.getsignal(number)
                if previous is None or previous == signal.SIG_IGN:
                    continue  # a handler not set from Python, or ignored: left as it is
                self._previous[number] = previous
                signal.signal(number, self._hold)
        except BaseException:
            self._restore()
            raise
        return self

    def _hold(self, number: int, frame: FrameType | None) -> None:
        self.pending.append(number)

    def _restore(self) -> None:
        for number, previous in self._previous.items():
            signal.signal(number, previous)  # type: ignore[arg-type]
        self._previous = {}

    def __exit__(self, kind: type[BaseException] | None, error: BaseException | None,
                 trace: TracebackType | None) -> None:
        self._restore()
        for number in dict.fromkeys(self.pending):
            signal.raise_signal(number)  # its handler runs now; a KeyboardInterrupt leaves


def _clean_up_after_dead_runs(directories: set[Path]) -> None:
    """Remove the temporaries (.NAME.tmp-PID) of runs that no longer exist, and put back a
    backup (.NAME.old-PID) whose file is missing, or remove it when the file is there: what
    a run killed without warning (SIGKILL, power loss) leaves. Files of a live process and
    every other name are left alone."""
    for directory in directories:
        try:
            entries = list(directory.iterdir())
        except OSError:
            continue  # not there yet, or unreadable: write_files reports what matters
        for entry in entries:
            own = _OWN_TEMPORARY.fullmatch(entry.name)
            if own is None or _alive(int(own["pid"])) or not _regular(entry):
                continue
            original = entry.with_name(own["name"])
            with suppress(OSError):
                if own["kind"] == "old" and not original.exists():
                    os.replace(entry, original)
                else:
                    entry.unlink()


def _regular(path: Path) -> bool:
    try:
        return stat.S_ISREG(path.lstat().st_mode)
    except OSError:
        return False


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _beside(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{kind}-{os.getpid()}")


def _roll_back(placed: list[Path], backups: dict[Path, Path], temporaries: dict[Path, Path],
               made_dirs: list[Path]) -> None:
    """Undo a partial write: new files out, old files back, temporaries and new dirs gone."""
    undo: list[Callable[[], object]] = [*(partial(p.unlink, missing_ok=True) for p in placed),
            *(partial(os.replace, backup, p) for p, backup in backups.items()),
            *(partial(t.unlink, missing_ok=True) for t in temporaries.values()),
            *(d.rmdir for d in reversed(made_dirs))]
    for action in undo:
        with suppress(OSError):  # do all that can be undone; the first error is reported
            action()


def _refusal(path: Path | None, err: OSError) -> UserError:
    where = path if path is not None else "the output directory"
    for marker in (".tmp-", ".old-"):  # name the file the user asked for, not our temporary
        if path is not None and marker in path.name and path.name.startswith("."):
            where = path.with_name(path.name[1:].rsplit(marker, 1)[0])
    return UserError(f"cannot write files to {where}: {err.strerror}; nothing was changed")


def _same_content(path: Path, content: str | bytes) -> bool:
    try:
        data = content if isinstance(content, bytes) else content.encode("utf-8")
        return path.is_file() and path.read_bytes() == data
    except OSError:
        return False


def _make_parents(directory: Path, made: list[Path]) -> None:
    missing = []
    for parent in [directory, *directory.parents]:
        if parent.exists():
            if not parent.is_dir():
                raise NotADirectoryError(20, "Not a directory", str(parent))
            break
        missing.append(parent)
    for parent in reversed(missing):
        parent.mkdir()
        made.append(parent)
