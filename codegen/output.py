"""Writing files all or nothing (generated code, plots, tables, a tuned configuration): a
failure leaves the previous output as it was, and no temporary behind."""

from __future__ import annotations

import os
import stat
from contextlib import suppress
from functools import partial
from pathlib import Path

from codegen.errors import UserError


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
    the directories made for them, and raises one UserError.
    """
    changed = {p: text for p, text in files.items() if not _same_content(p, text)}
    check_writable(list(changed))
    made_dirs: list[Path] = []
    temporaries: dict[Path, Path] = {}
    backups: dict[Path, Path] = {}
    placed: list[Path] = []
    try:
        for path, text in changed.items():
            _make_parents(path.parent, made_dirs)
            temp = _beside(path, "tmp")
            with open(temp, "wb") as handle:
                temporaries[path] = temp  # it exists from here on
                handle.write(text if isinstance(text, bytes) else text.encode("utf-8"))
        for path in changed:
            if path.exists():
                backup = _beside(path, "old")
                os.replace(path, backup)
                backups[path] = backup
        for path, temp in temporaries.items():
            os.replace(temp, path)
            placed.append(path)
    except OSError as err:
        _roll_back(placed, backups, temporaries, made_dirs)
        raise _refusal(Path(err.filename) if err.filename else None, err) from None
    for backup in backups.values():
        backup.unlink(missing_ok=True)
    return list(changed)


def _beside(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{kind}-{os.getpid()}")


def _roll_back(placed: list[Path], backups: dict[Path, Path], temporaries: dict[Path, Path],
               made_dirs: list[Path]) -> None:
    """Undo a partial write: new files out, old files back, temporaries and new dirs gone."""
    undo = [*(partial(p.unlink, missing_ok=True) for p in placed),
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
