"""A duty cycle: the motion and the load a machine goes through, noise-free, from which the
simulated world (`firmware_sim.world.plant`) makes a recording with exact truth.

Two forms, both validated against the configuration's declared envelope with one message
naming what is wrong and what is allowed:

- a CSV with columns `t` (s), `x` (m), `F` (N) and optionally `v` (m/s) and `a` (m/s^2): the
  planned trajectory, sampled at least at the sampling rate. Between the rows x is
  interpolated by a monotone cubic (PCHIP: a hold stays exactly still, a move never
  overshoots), and v and a are its first and second derivatives; given as columns, v and a
  are interpolated linearly instead. F is interpolated linearly. Read as recordings are
  (`codegen.records.table`: ',', ';' or tab, units in the header, other columns ignored).
- a TOML file of segments (`docs/duty_cycle.md`): `start` (m), optional `repeat`, and a list
  `[[segment]]`, each either a move (`move` m, `v_max` m/s, `a_max` m/s^2) or a hold (`hold`
  s), with a load: a constant (N), a ramp `[from, to]` over the segment, or a table
  `{t = [...], F = [...]}` (s from the segment's start, linear, held beyond its ends).

A move accelerates along a raised cosine up to a_max (so the jerk is bounded and continuous),
coasts at v_max when the distance allows, and brakes the same way: the velocity peaks at
min(v_max, sqrt(|move| a_max / 2)).
"""

from __future__ import annotations

import csv
import difflib
import math
import sys
import tomllib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from scipy.interpolate import PchipInterpolator

from codegen.config import Config
from codegen.errors import UserError
from codegen.output import open_regular
from codegen.records.table import Header, check_cells, number, read_header

#: The longest duty cycle accepted, s (the simulated world samples it ten times finer).
MAX_DURATION = 3600.0
#: The most samples at the sampling rate a duty cycle may give.
MAX_SAMPLES = 4_000_000
#: The load's bound, N, where the configuration declares no ranges.F (a recording's too).
FORCE_LIMIT = 1e10
#: How far past a declared range a value may lie, relative to the range's width (rounding).
RANGE_SLACK = 1e-9
#: The most periods `repeat` may ask for (MAX_DURATION bounds their total length).
MAX_REPEAT = 100_000
#: Samples evaluated at a time (the temporaries of a long duty cycle stay in tens of MB).
CHUNK = 1 << 18
#: Relative slack on the sampling-rate rule for CSV rows (timestamps carry rounding).
PERIOD_TOLERANCE = 1e-6
CSV_REQUIRED = ("t", "x", "F")
TOP_KEYS = ("start", "repeat", "segment")
MOVE_KEYS = ("move", "v_max", "a_max", "load")
HOLD_KEYS = ("hold", "load")

#: The largest finite double: a TOML integer beyond it has no float value.
_LARGEST = sys.float_info.max

Motion = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class DutyCycle:
    """A named duty cycle: `motion(t)` gives x, v, a and `load(t)` the load F, exactly, for
    0 <= t <= duration."""

    name: str
    duration: float
    motion: Motion
    load: Callable[[np.ndarray], np.ndarray]

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """x, v, a at times t (the interface of the simulated world's motions)."""
        return self.motion(t)


def load_duty_cycle(path: str | Path, config: Config) -> DutyCycle:
    """Read and validate a duty cycle file: TOML (by its .toml ending) or CSV."""
    path = Path(path)
    try:
        with open_regular(path, "duty cycle", encoding="utf-8-sig") as handle:  # a BOM too
            text = handle.read()
    except OSError as err:
        raise UserError(f"cannot read duty cycle {path}: {err.strerror}") from None
    except UnicodeDecodeError:
        raise UserError(f"duty cycle {path}: not UTF-8 text") from None
    where = f"duty cycle {path}"
    duty = (_from_toml(text, where, path.stem) if path.suffix.lower() == ".toml"
            else _from_csv(text, where, path.stem, config))
    check_duty_cycle(duty, config, where)
    return duty


def check_duty_cycle(duty: DutyCycle, config: Config, where: str) -> None:
    """The duty cycle's motion and load, sampled at the sampling rate, inside the declared
    envelope (ranges.x, v, a, F) and of an accepted length."""
    if not 0.0 < duty.duration <= MAX_DURATION:
        raise UserError(f"{where}: lasts {duty.duration:g} s; allowed: more than 0 and at most "
                        f"{MAX_DURATION:g} s")
    samples = math.floor(duty.duration * config.fs) + 1
    if samples > MAX_SAMPLES:
        raise UserError(f"{where}: {duty.duration:g} s at sampling.fs = {config.fs:g} Hz is "
                        f"{samples} samples; allowed: at most {MAX_SAMPLES}")
    if samples < 2:
        raise UserError(f"{where}: lasts {duty.duration:g} s, less than one sampling period "
                        f"({config.Ts:g} s); allowed: a duty cycle of at least one period")
    t = np.arange(samples) * config.Ts
    x, v, a = duty.motion(t)
    load = duty.load(t)
    r = config.ranges
    force = r.F if r.F is not None else (-FORCE_LIMIT, FORCE_LIMIT)
    for name, values, (low, high), unit in (("x", x, r.x, "m"), ("v", v, r.v, "m/s"),
                                            ("a", a, r.a, "m/s^2"), ("F", load, force, "N")):
        if not np.all(np.isfinite(values)):
            raise UserError(f"{where}: {name} is not finite at t = "
                            f"{t[np.argmax(~np.isfinite(values))]:g} s")
        slack = RANGE_SLACK * (high - low)
        outside = (values < low - slack) | (values > high + slack)
        if outside.any():
            k = int(np.argmax(outside))
            key = f"ranges.{name}" if name != "F" or r.F is not None else "the force limit"
            raise UserError(f"{where}: {name} = {values[k]:.6g} {unit} at t = {t[k]:g} s is "
                            f"outside {key} = [{low:g}, {high:g}] {unit}; allowed: a duty "
                            "cycle inside the declared envelope")


def _suggest(name: str, allowed: tuple[str, ...]) -> str:
    close = difflib.get_close_matches(name, allowed, n=1)
    return f"allowed: {', '.join(allowed)}" + (f"; did you mean '{close[0]}'?" if close else "")


def _number(where: str, label: str, value: Any, positive: bool = False) -> float:
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > _LARGEST:
        raise UserError(f"{where}: {label} = an integer of {len(str(abs(value)))} digits, "
                        "beyond a double; a finite number is needed")
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value):
        raise UserError(f"{where}: {label} = {value!r}; a finite number is needed")
    if positive and value <= 0:
        raise UserError(f"{where}: {label} = {value:g}; allowed: > 0")
    return float(value)


# --- the TOML form -----------------------------------------------------------------------


@dataclass(frozen=True)
class _Segment:
    start_time: float  # from the period's start
    duration: float
    offset: float  # x at its start, from the period's start position
    #: a move's signed distance, peak speed and acceleration time (0 for a hold)
    distance: float
    peak: float
    ramp: float
    load: Callable[[np.ndarray], np.ndarray]  # of the time since the segment's start


def _load_of(where: str, label: str, value: Any, duration: float
             ) -> Callable[[np.ndarray], np.ndarray]:
    if isinstance(value, int | float) and not isinstance(value, bool):
        level = _number(where, label, value)
        return lambda tau: np.full(np.shape(tau), level)
    if isinstance(value, list):
        if len(value) != 2:
            raise UserError(f"{where}: {label} = {value!r}; a ramp is [from, to] (two numbers)")
        first, last = (_number(where, f"{label}[{i}]", v) for i, v in enumerate(value))
        return lambda tau: first + (last - first) * np.clip(tau / duration, 0.0, 1.0)
    if isinstance(value, dict):
        if set(value) != {"t", "F"}:
            raise UserError(f"{where}: {label} has keys {sorted(value)}; a table is "
                            "{t = [...], F = [...]}")
        times, forces = value["t"], value["F"]
        if not (isinstance(times, list) and isinstance(forces, list)
                and len(times) == len(forces) >= 1):
            raise UserError(f"{where}: {label}: t and F must be lists of the same length, "
                            "at least one point")
        ts = np.array([_number(where, f"{label}.t[{i}]", v) for i, v in enumerate(times)])
        fs = np.array([_number(where, f"{label}.F[{i}]", v) for i, v in enumerate(forces)])
        if np.any(np.diff(ts) <= 0):
            raise UserError(f"{where}: {label}.t must increase")
        return lambda tau: np.interp(tau, ts, fs)
    raise UserError(f"{where}: {label} = {value!r}; allowed: a number (N), a ramp [from, to] "
                    "or a table {t = [...], F = [...]}")


def _segments(raw: dict[str, Any], where: str) -> tuple[list[_Segment], float, int]:
    """One period's segments, the start position and the number of periods (the periods
    are not listed out: a long repeat costs nothing until it is evaluated)."""
    for key in raw:
        if key not in TOP_KEYS:
            raise UserError(f"{where}: unknown key {key!r}; {_suggest(key, TOP_KEYS)}")
    if "start" not in raw or "segment" not in raw:
        raise UserError(f"{where}: needs start (m) and a list of [[segment]]")
    start = _number(where, "start", raw["start"])
    repeat = raw.get("repeat", 1)
    if isinstance(repeat, bool) or not isinstance(repeat, int) or not 1 <= repeat <= MAX_REPEAT:
        raise UserError(f"{where}: repeat = {repeat!r}; allowed: an integer from 1 to "
                        f"{MAX_REPEAT}")
    listed = raw["segment"]
    if not isinstance(listed, list) or not listed or not all(isinstance(s, dict)
                                                             for s in listed):
        raise UserError(f"{where}: segment must be a list of tables ([[segment]])")
    out: list[_Segment] = []
    t = x = 0.0
    for i, seg in enumerate(listed):
        label = f"segment {i + 1}"
        kind = "move" if "move" in seg else "hold" if "hold" in seg else None
        if kind is None:
            raise UserError(f"{where}: {label} has neither move (m) nor hold (s)")
        allowed = MOVE_KEYS if kind == "move" else HOLD_KEYS
        if "move" in seg and "hold" in seg:
            raise UserError(f"{where}: {label} has both move and hold; allowed: a segment is "
                            "either a move (move, v_max, a_max, load) or a hold (hold, load)")
        for key in seg:
            if key not in allowed:
                raise UserError(f"{where}: {label}: unknown key {key!r} for a {kind}; "
                                f"{_suggest(key, allowed)}")
        if kind == "hold":
            duration = _number(where, f"{label}.hold", seg["hold"], positive=True)
            distance = peak = ramp = 0.0
        else:
            missing = [k for k in ("v_max", "a_max") if k not in seg]
            if missing:
                raise UserError(f"{where}: {label} (a move) needs {' and '.join(missing)}")
            distance = _number(where, f"{label}.move", seg["move"])
            if distance == 0.0:
                raise UserError(f"{where}: {label}.move = 0; a move needs a distance "
                                "(a pause is a hold)")
            v_max = _number(where, f"{label}.v_max", seg["v_max"], positive=True)
            a_max = _number(where, f"{label}.a_max", seg["a_max"], positive=True)
            peak = min(v_max, math.sqrt(abs(distance) * a_max / 2.0))
            if peak == 0.0:  # |move| a_max / 2 underflows: the move would never end
                raise UserError(f"{where}: {label}: move = {distance:g} m at a_max = "
                                f"{a_max:g} m/s^2 never reaches a speed; allowed: a move "
                                f"that lasts at most {MAX_DURATION:g} s")
            ramp = 2.0 * peak / a_max
            duration = 2.0 * ramp + (abs(distance) - peak * ramp) / peak
        load = _load_of(where, f"{label}.load", seg.get("load", 0.0), duration)
        out.append(_Segment(t, duration, x, distance, peak, ramp, load))
        t += duration
        x += distance
    return out, start, repeat


def _rise(s: np.ndarray, A: np.ndarray, w: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Displacement, speed and acceleration s after the start of a raised-cosine
    acceleration of peak A and angular frequency w."""
    cosine = np.cos(w * s)
    a = 0.5 * A * (1.0 - cosine)
    v = 0.5 * A * (s - np.sin(w * s) / w)
    x = 0.5 * A * (s**2 / 2.0 + (cosine - 1.0) / w**2)
    return x, v, a


def _move_shape(tau: np.ndarray, duration: np.ndarray, distance: np.ndarray,
                peak: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Displacement, speed and acceleration of moves at times tau since their starts, each
    sample with its own move's parameters (for a positive distance; the caller applies the
    sign)."""
    A = 2.0 * peak / T  # the peak acceleration, a_max
    w = 2.0 * math.pi / T
    coast = duration - 2.0 * T
    x, v, a = np.zeros_like(tau), np.zeros_like(tau), np.zeros_like(tau)
    down = tau >= T + coast
    up = (tau < T) & ~down
    x[up], v[up], a[up] = _rise(tau[up], A[up], w[up])
    cruise = (tau >= T) & ~down
    x[cruise] = peak[cruise] * T[cruise] / 2.0 + peak[cruise] * (tau[cruise] - T[cruise])
    v[cruise] = peak[cruise]
    s = duration[down] - tau[down]  # braking is the rise run backwards from the end
    xd, vd, ad = _rise(np.maximum(s, 0.0), A[down], w[down])
    x[down], v[down], a[down] = np.abs(distance[down]) - xd, vd, -ad
    return x, v, a


def _locate(segments: list[_Segment], repeat: int, t: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each time: its period, its segment (an index into one period's) and the time
    since that segment's start, clipped to the segment."""
    period = segments[-1].start_time + segments[-1].duration
    starts = np.array([s.start_time for s in segments])
    durations = np.array([s.duration for s in segments])
    k = np.clip(np.floor(t / period), 0, repeat - 1)
    within = t - k * period
    index = np.clip(np.searchsorted(starts, within, side="right") - 1, 0, len(segments) - 1)
    return k, index, np.clip(within - starts[index], 0.0, durations[index])


def _segment_motion(segments: list[_Segment], start: float, repeat: int) -> Motion:
    advance = segments[-1].offset + segments[-1].distance  # x gained by each period
    column = {name: np.array([getattr(s, name) for s in segments])
              for name in ("duration", "offset", "distance", "peak", "ramp")}

    def chunk(t: np.ndarray) -> tuple[np.ndarray, ...]:
        k, index, tau = _locate(segments, repeat, t)
        here = {name: values[index] for name, values in column.items()}
        relative = here["offset"].copy()  # x from the period's start position
        v, a = np.zeros_like(t), np.zeros_like(t)
        move = here["distance"] != 0.0
        dx, dv, da = _move_shape(tau[move], *(here[n][move] for n in
                                              ("duration", "distance", "peak", "ramp")))
        sign = np.sign(here["distance"][move])
        relative[move] += sign * dx
        v[move], a[move] = sign * dv, sign * da
        return (start + k * advance) + relative, v, a

    return cast(Motion, _in_chunks(chunk))  # chunk's three arrays, chunked


def _in_chunks(f: Callable[[np.ndarray], tuple[np.ndarray, ...]]
               ) -> Callable[[np.ndarray], tuple[np.ndarray, ...]]:
    """f applied CHUNK samples at a time: its temporaries stay small on the simulated
    world's grid, ten times finer than the sampling."""
    def chunked(t: np.ndarray) -> tuple[np.ndarray, ...]:
        t = np.asarray(t, dtype=np.float64)
        flat = t.ravel()
        outputs: tuple[np.ndarray, ...] = ()
        for i in range(0, max(flat.size, 1), CHUNK):
            part = f(flat[i:i + CHUNK])
            outputs = outputs or tuple(np.empty(flat.size) for _ in part)
            for output, values in zip(outputs, part, strict=True):
                output[i:i + CHUNK] = values
        return tuple(output.reshape(t.shape) for output in outputs)

    return chunked


def _segment_load(segments: list[_Segment], repeat: int) -> Callable[[np.ndarray], np.ndarray]:
    def chunk(t: np.ndarray) -> tuple[np.ndarray]:
        _, index, tau = _locate(segments, repeat, t)
        out = np.empty_like(t)
        order = np.argsort(index, kind="stable")  # the samples grouped by segment
        for group in np.split(order, np.flatnonzero(np.diff(index[order])) + 1):
            if group.size:
                out[group] = segments[index[group[0]]].load(tau[group])
        return (out,)

    chunked = _in_chunks(chunk)
    return lambda t: chunked(t)[0]


def _from_toml(text: str, where: str, name: str) -> DutyCycle:
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{where}: not valid TOML: {err}") from None
    except RecursionError:
        raise UserError(f"{where}: values nested too deeply to read") from None
    except ValueError as err:  # an integer longer than Python converts (int_max_str_digits)
        raise UserError(f"{where}: cannot read a number in it ({str(err).split(':')[0]}); "
                        "a finite number is needed") from None
    segments, start, repeat = _segments(raw, where)
    period = segments[-1].start_time + segments[-1].duration
    return DutyCycle(name, repeat * period, _segment_motion(segments, start, repeat),
                     _segment_load(segments, repeat))


# --- the CSV form ------------------------------------------------------------------------


#: The columns of a duty cycle's CSV form and the SI units they are read in.
CSV_UNITS = {"t": "s", "x": "m", "F": "N", "v": "m/s", "a": "m/s^2"}
CSV_OPTIONAL = tuple(c for c in CSV_UNITS if c not in CSV_REQUIRED)


def _rows(header: Header, lines: list[str], where: str) -> list[list[str]]:
    """The cells of each line after the header; a line the csv module cannot read (a field
    beyond its limit, say) is named by its number in the file."""
    try:
        return header.split(lines)
    except csv.Error:
        for number_in_file, line in enumerate(lines, start=2):
            try:
                header.split([line])
            except csv.Error as err:
                raise UserError(f"{where}: line {number_in_file} is not a CSV row ({err}); "
                                "allowed: numbers separated by ',', ';' or a tab") from None
        raise


def _from_csv(text: str, where: str, name: str, config: Config) -> DutyCycle:
    lines = text.splitlines()
    if not lines:
        raise UserError(f"{where}: empty; a header t, x, F (and optionally v, a) is needed")
    header = read_header(lines[0], where, CSV_UNITS, CSV_REQUIRED)
    values: list[list[float]] = []
    numbers_of_rows: list[int] = []  # the file's line of each row of values
    for row_number, row in enumerate(_rows(header, lines[1:], where), start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        check_cells(header, row, where, row_number)
        values.append([number(header, row[i], where, row_number, column)
                       for column, i in header.index.items()])
        numbers_of_rows.append(row_number)
    if len(values) < 2:
        raise UserError(f"{where}: {len(values)} rows of data; at least 2 are needed")
    data = dict(zip(header.index, np.array(values).T, strict=True))
    t = data["t"]
    steps = np.diff(t)
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise UserError(f"{where}: t does not increase at row {numbers_of_rows[k + 1]} "
                        f"({t[k + 1]:g} s after {t[k]:g} s); allowed: strictly increasing time")
    # each time carries the rounding of its magnitude; a difference of two, twice that (as
    # for a recording's times)
    rounding = 2.0 * math.ulp(float(np.max(np.abs(t))))
    if steps.max() > config.Ts * (1.0 + PERIOD_TOLERANCE) + rounding:
        k = int(np.argmax(steps))
        raise UserError(f"{where}: rows {numbers_of_rows[k]} and {numbers_of_rows[k + 1]} "
                        f"are {steps[k]:.9g} s apart, coarser than the sampling period "
                        f"{config.Ts:g} s; allowed: a trajectory at least at the sampling rate "
                        "(sampling.fs)")
    t0 = t - t[0]
    if "v" in data and "a" in data:
        position = PchipInterpolator(t0, data["x"])

        def motion(at: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            at = np.clip(at, 0.0, t0[-1])
            return position(at), np.interp(at, t0, data["v"]), np.interp(at, t0, data["a"])
    elif "v" in data or "a" in data:
        raise UserError(f"{where}: columns v and a come together (both given, or both derived "
                        "from x)")
    else:
        position = PchipInterpolator(t0, data["x"])
        speed, acceleration = position.derivative(1), position.derivative(2)

        def motion(at: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            at = np.clip(at, 0.0, t0[-1])
            return position(at), speed(at), acceleration(at)

    force = data["F"]
    return DutyCycle(name, float(t0[-1]), motion,
                     lambda at: np.interp(np.clip(at, 0.0, t0[-1]), t0, force))
