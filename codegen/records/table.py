"""CSV tables from outside (recordings, duty cycles), read one way by every reader: a file
exported by a spreadsheet or a data logger is either read, or refused with one line naming
what was found and what is allowed.

Accepted: cells separated by ',', ';' or a tab (whichever splits the header into the most
cells); with ';' or a tab, a decimal comma; a unit after a column's name (`t [s]`, `t (s)`)
when it is the SI unit the column is read in; columns of other names, which are ignored
(their cells are not read, so they may hold text). Refused, naming the row and the column:
a cell that is not a plain decimal number (digit group separators such as `4_680_252`
included), a row with more or fewer cells than the header (a trailing delimiter included).
"""

from __future__ import annotations

import csv
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from codegen.errors import UserError

#: The delimiters accepted, and how a message names them.
DELIMITERS = {",": "','", ";": "';'", "\t": "a tab"}
#: A plain decimal number: what every reader and numpy's fast path agree on.
NUMBER = re.compile(r"\s*[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\s*")
#: A header cell: a column's name, optionally followed by its unit in brackets.
NAMED = re.compile(r"(?P<name>.*?)\s*(?:\[(?P<bracket>[^\]]*)\]|\((?P<paren>[^)]*)\))?")
#: Other spellings of the units, as loggers write them.
UNIT_SPELLINGS = {"m/s²": "m/s^2", "m/s2": "m/s^2", "m/s/s": "m/s^2", "m·s^-2": "m/s^2",
                  "m/s^-1": "m/s"}


@dataclass(frozen=True)
class Header:
    """The header of a table: its dialect, its cells as written, and where each column read
    is among them."""

    delimiter: str
    cells: tuple[str, ...]
    index: dict[str, int]

    @property
    def decimal_comma(self) -> bool:
        """Whether a ',' in a cell is a decimal point (it cannot separate cells there)."""
        return self.delimiter != ","

    def dialect(self) -> str:
        """How the file was read, for messages."""
        return (f"cells separated by {DELIMITERS[self.delimiter]}"
                + (", decimal comma or point" if self.decimal_comma else ""))

    def split(self, lines: Sequence[str]) -> list[list[str]]:
        """The cells of each line (quotes as the csv module reads them)."""
        return list(csv.reader(lines, delimiter=self.delimiter))


def _cells(line: str, delimiter: str) -> list[str]:
    try:
        return next(csv.reader([line], delimiter=delimiter), [])
    except csv.Error:
        return [line]


def _fold(name: str) -> str:
    return re.sub(r"[^0-9a-z]", "", name.casefold())


def read_header(line: str, where: str, units: Mapping[str, str],
                required: Sequence[str]) -> Header:
    """The header line of a table whose columns are `units` ({name: SI unit}), of which
    `required` must be present; one UserError naming what was found otherwise."""
    line = line.lstrip("\ufeff").rstrip("\r\n")
    delimiter = max(DELIMITERS, key=lambda d: len(_cells(line, d)))  # ',' on a tie
    try:
        cells = tuple(cell.strip() for cell in next(csv.reader([line], delimiter=delimiter)))
    except (csv.Error, StopIteration) as err:
        raise UserError(f"{where}: line 1 is not a CSV header ({err})") from None
    index: dict[str, int] = {}
    twice: set[str] = set()
    ignored: list[str] = []
    for i, cell in enumerate(cells):
        named = NAMED.fullmatch(cell)
        name = named["name"] if named else cell
        if name not in units:
            ignored.append(cell)
            continue
        if name in index:
            twice.add(name)
        index[name] = i
        unit = (named["bracket"] if named["bracket"] is not None else named["paren"]) \
            if named else None
        if unit is not None:
            spelled = re.sub(r"\s+", "", unit)
            if UNIT_SPELLINGS.get(spelled, spelled) != units[name]:
                raise UserError(f"{where}: column {cell!r} is in {unit.strip() or 'no unit'}, "
                                f"but {name} is read in {units[name]}; allowed: {name!r} or "
                                f"'{name} [{units[name]}]' (convert the column to SI units)")
    if twice:
        raise UserError(f"{where}: column(s) {', '.join(sorted(twice))} appear more than once "
                        "in the header; each column must be named once")
    for cell in ignored:
        near = [c for c in units if c not in index and _fold(c) == _fold(cell)]
        if near:
            raise UserError(f"{where}: column {cell!r} is not one of {', '.join(units)}; did "
                            f"you mean {near[0]!r}? (column names are case-sensitive)")
    missing = [c for c in required if c not in index]
    if missing:
        optional = [c for c in units if c not in required]
        found = ", ".join(repr(c) for c in cells) or "nothing"
        raise UserError(f"{where}: missing column(s) {', '.join(missing)}; the header holds "
                        f"{found} ({DELIMITERS[delimiter]} between cells); needed: "
                        f"{', '.join(required)}"
                        + (f" (and optionally {', '.join(optional)})" if optional else "")
                        + ", separated by ',', ';' or a tab")
    return Header(delimiter, cells, index)


def check_cells(header: Header, cells: Sequence[str], where: str, row: int) -> None:
    """One UserError naming the row and the cell when a row has more or fewer cells than
    the header."""
    n = len(header.cells)
    if len(cells) > n:
        trailing = all(not c.strip() for c in cells[n:])
        why = (f" (a trailing {DELIMITERS[header.delimiter]}?)" if trailing else
               " (decimal commas? with ',' between cells they split numbers: separate the "
               "cells by ';' or a tab)" if header.delimiter == "," else "")
        raise UserError(f"{where}: row {row} has {len(cells)} cells, the header has {n}: "
                        f"cell {n + 1}, after column {header.cells[-1]!r}, is "
                        f"{cells[n][:40]!r}{why}; allowed: one cell per column of the header")
    if len(cells) < n:
        raise UserError(f"{where}: row {row} has {len(cells)} cells, the header has {n}: "
                        f"column {header.cells[len(cells)]!r} is missing")


def number(header: Header, cell: str, where: str, row: int, column: str) -> float:
    """A cell's value, or one UserError naming the row and the column and saying why not."""
    text = cell.replace(",", ".", 1) if header.decimal_comma and "." not in cell else cell
    if NUMBER.fullmatch(text):
        value = float(text)
        if math.isfinite(value):
            return value
        raise UserError(f"{where}: row {row}, column {column}: {cell[:40]!r} is not finite")
    try:
        parsed: float | None = float(text)
    except ValueError:
        parsed = None
    if parsed is not None and not math.isfinite(parsed):
        raise UserError(f"{where}: row {row}, column {column}: {cell[:40]!r} is not finite")
    raise UserError(f"{where}: row {row}, column {column}: {cell[:40]!r} is not a "
                    f"number{_why(cell)}; allowed: a decimal number such as 1.5e6 or -0.25"
                    + (" (or 1,5e6)" if header.decimal_comma else ""))


def _why(cell: str) -> str:
    """What makes a cell that looks like a number not one."""
    if not cell.strip():
        return " (the cell is empty)"
    if re.fullmatch(r"\s*[+-]?[0-9]+(?:[_' ][0-9]+)+(?:[.,][0-9]*)?\s*", cell):
        plain = re.sub(r"[_' ]", "", cell.strip())
        return f" (digit group separators are not read: write {plain})"
    if re.fullmatch(r"\s*[+-]?[0-9]+(?:[.,][0-9]+){2,}\s*", cell):
        return " (digit group separators are not read: write the number without them)"
    return ""
