"""Configuration: a TOML file (or the built-in default) read, validated and resolved into values.

Every rule names the key, the value and what is allowed; the first broken rule raises a
UserError, before anything is generated.
"""

from __future__ import annotations

import difflib
import hashlib
import json
import math
import re
import sys
import tomllib
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from codegen.config.actuator import chattering
from codegen.config.gains import STA_K1_PER_SQRT_K2, STA_K2_PER_L, binomial_gains
from codegen.config.names import check_name, check_pair
from codegen.config.schema import SCHEMA, WORDS, Key, allowed_magnitudes
from codegen.errors import UserError
from codegen.output import open_regular


@dataclass(frozen=True)
class PlantParams:
    m: float
    A: float
    n: float


@dataclass(frozen=True)
class FrictionParams:
    Fc: float
    Fs: float
    V: float
    delta: float
    s: float
    sigma: float
    alpha: float
    tau: float


@dataclass(frozen=True)
class StaConfig:
    name: str
    L: float
    k1: float
    k2: float


@dataclass(frozen=True)
class HosmConfig:
    name: str
    order: int
    L: float
    gains: tuple[float, ...]
    discretisation: str
    #: what G filters: "estimate" (eq. 29) or "inertia" (m a only)
    filter: str = "estimate"
    #: a Butterworth low-pass on u (with "inertia"): its order (0: none) and cut-off, rad/s
    pressure_filter_order: int = 0
    pressure_cutoff: float | None = None


#: The HOSM keys of the variants that issue 14 added, at the paper's semantics.
HOSM_PAPER_VARIANT = {"filter": "estimate", "pressure_filter_order": 0, "pressure_cutoff": None}


@dataclass(frozen=True)
class StandstillConfig:
    """friction.standstill, its band, m/s, and the rest detector's travel, m (None: derived,
    `codegen.model.estimators.standstill_band` and `rest_detector`)."""

    mode: str
    band: float | None
    travel: float | None = None


@dataclass(frozen=True)
class FilterConfig:
    numerator: tuple[float, ...]
    denominator: tuple[float, ...]
    discretisation: str


@dataclass(frozen=True)
class Q31Config:
    rounding: str
    margin: float


@dataclass(frozen=True)
class ActuatorConfig:
    """The actuator data of the chattering analysis (eqs. 18-22), resolved."""

    omega_v: float
    zeta_v: float
    omega_h: float
    zeta_h: float
    K_omega: float


@dataclass(frozen=True)
class TuneConfig:
    cutoff_ratio: float
    filter_order: int
    hosm_gains: str
    L_span: float
    L_grid: int


#: sensors.input of a configuration already in the step's units (`codegen.model.counts`):
#: never read from a file.
COUNT_UNITS = "counts, in count units"


@dataclass(frozen=True)
class CountMap:
    """A sensor's linear map from its raw word to SI, value = scale count + offset, given
    as two points (the counts and the values they read)."""

    counts: tuple[int, int]
    value: tuple[float, float]

    @property
    def scale(self) -> float:
        """SI units per count."""
        return (self.value[1] - self.value[0]) / (self.counts[1] - self.counts[0])

    @property
    def offset(self) -> float:
        """The value that count 0 reads."""
        return self.value[0] - self.scale * self.counts[0]

    def count_of(self, value: float) -> float:
        """The (real) count that reads `value`."""
        return (value - self.offset) / self.scale

    def value_of(self, count: float) -> float:
        return self.scale * count + self.offset


@dataclass(frozen=True)
class SensorConfig:
    """The stroke and pressure sensors: step (LSB) and RMS noise before quantisation, in m
    and Pa. What depends on the sensors (the standstill band and travel, tune's
    predictions, the simulated recordings) is derived from these."""

    x_resolution: float = 1.0e-6
    x_noise: float = 0.3e-6
    p_resolution: float = 25.0e6 / 65536
    p_noise: float = 1.5e3
    #: "si": inputs in SI units; "counts": the sensors' raw words, through `maps`
    input: str = "si"
    word: str = "uint16"
    x: CountMap | None = None
    p_r: CountMap | None = None
    p_l: CountMap | None = None

    @property
    def counts(self) -> bool:
        return self.input in ("counts", COUNT_UNITS)

    def map_of(self, name: str) -> CountMap:
        """The count map of input `name` (counts mode only)."""
        found = getattr(self, name)
        assert found is not None, "counts mode validates every map"
        return found

    @property
    def x_error(self) -> float:
        """The RMS error of one stroke reading: noise and quantisation (step^2 / 12)."""
        return math.sqrt(self.x_noise**2 + self.x_resolution**2 / 12.0)

    @property
    def p_error(self) -> float:
        """The RMS error of one pressure reading, likewise."""
        return math.sqrt(self.p_noise**2 + self.p_resolution**2 / 12.0)


@dataclass(frozen=True)
class AccuracyConfig:
    """The user's accuracy requirement on the force estimate, N (None: not required)."""

    force_rms: float | None = None
    force_max: float | None = None
    holding_rms: float | None = None

    @property
    def required(self) -> bool:
        return any(v is not None for v in (self.force_rms, self.force_max, self.holding_rms))


@dataclass(frozen=True)
class Ranges:
    """The declared physical envelope of the machine: the q31 formats follow from it."""

    x: tuple[float, float]
    p_r: tuple[float, float]
    p_l: tuple[float, float]
    v: tuple[float, float]
    a: tuple[float, float]
    #: bounds of the 3rd, 4th, ... derivative of x: one per HOSM state above the acceleration
    derivatives: tuple[float, ...]
    #: the load force the estimate may report; None: derived from the pressures and areas
    F: tuple[float, float] | None

    def derivative(self, k: int) -> tuple[float, float]:
        """The envelope of the k-th time derivative of the stroke (k = 0 is x itself)."""
        if k < 3:
            return (self.x, self.v, self.a)[k]
        bound = self.derivatives[k - 3]
        return (-bound, bound)


@dataclass(frozen=True)
class Invocation:
    """How the generated files were asked for: what the preamble's regenerate command repeats
    (`codegen.targets.c_common.regenerate_command`). Not a value the code depends on, so not
    in the digest."""

    #: the configuration file as the user named it (no absolute path added); None: built in
    path: str | None = None
    #: the estimator selection of the run (--estimator)
    estimator: str = "all"


@dataclass(frozen=True)
class Config:
    """A validated configuration; `source` says where it came from (for the C preamble)."""

    plant: PlantParams
    friction: FrictionParams
    fs: float
    sta: StaConfig
    hosm: HosmConfig
    filter: FilterConfig
    q31: Q31Config
    ranges: Ranges
    actuator: ActuatorConfig
    tune: TuneConfig
    source: str
    standstill: StandstillConfig = StandstillConfig("paper", None)
    invocation: Invocation = Invocation()
    sensors: SensorConfig = SensorConfig()
    accuracy: AccuracyConfig = AccuracyConfig()

    @property
    def Ts(self) -> float:
        return 1.0 / self.fs

    def digest(self) -> str:
        """A short hash of the values the generated code depends on (not the design data of
        [actuator] and [tune]): the same values give the same generated files."""
        values = {k: v for k, v in asdict(self).items()
                  if k not in ("source", "actuator", "tune", "invocation", "accuracy")}
        # The variants enter only when switched on: the paper's configuration keeps the
        # digest, and so the generated files, that it had before they existed. The sensors
        # enter the code through the validity bit's bound (and the standstill rule's band).
        if self.standstill.mode == "paper":
            del values["standstill"]
        if not self.sensors.counts:
            for key in ("input", "word", "x", "p_r", "p_l"):
                del values["sensors"][key]
        for key, paper in HOSM_PAPER_VARIANT.items():
            if values["hosm"][key] == paper:
                del values["hosm"][key]
        text = json.dumps(values, sort_keys=True, default=list)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def load_config(path: str | Path | None = None) -> Config:
    """Read and validate a TOML configuration file; None gives the built-in default."""
    if path is None:
        return config_from_dict({}, source="built-in default (paper Table 1, docs/semantics.md)")
    given, path = str(path), Path(path)
    try:
        with open_regular(path, "configuration file") as handle:
            text = handle.read()
    except OSError as err:
        raise UserError(f"cannot read configuration file {path}: {err.strerror}") from None
    except UnicodeDecodeError:
        raise UserError(f"{path}: not UTF-8 text; a TOML file is needed") from None
    config = config_from_dict(read_toml(text, str(path)), source=path.name)
    return replace(config, invocation=Invocation(path=given))


def read_toml(text: str, source: str) -> dict[str, Any]:
    """Parse TOML text; any malformed text (also nesting deeper than the parser's recursion
    allows) is a UserError naming the source."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise UserError(f"{source}: not valid TOML: {err}") from None
    except RecursionError:
        raise UserError(f"{source}: values nested too deeply to read; the configuration "
                        "needs at most a list of numbers inside a table") from None
    except ValueError:  # an integer longer than Python converts (4300 digits)
        raise UserError(f"{source}: an integer of more than {sys.get_int_max_str_digits()} "
                        "digits; allowed: numbers a float64 holds") from None


def config_from_dict(raw: dict[str, Any], source: str = "dictionary") -> Config:
    """Validate a nested dict (the parsed TOML) against the schema and resolve derived values."""
    where = f"config error in {source}"
    values = _check_against_schema(raw, where)
    plant = PlantParams(**values["plant"])
    standstill_keys = {k: values["friction"].pop(k)
                       for k in ("standstill", "standstill_band", "standstill_travel")}
    friction = FrictionParams(**values["friction"])
    fs = values["sampling"]["fs"]
    sta = _resolve_sta(values["sta"])
    hosm = _resolve_hosm(values["hosm"], where)
    filt = FilterConfig(**values["filter"])
    q31 = Q31Config(**values["q31"])
    actuator = _resolve_actuator(values["actuator"], plant, friction, where)
    ranges = _resolve_ranges(values["ranges"], hosm.order, actuator, where)
    tune = _resolve_tune(values["tune"], where)
    standstill = StandstillConfig(*standstill_keys.values())
    config = Config(plant, friction, fs, sta, hosm, filt, q31, ranges, actuator, tune, source,
                    standstill, sensors=_resolve_sensors(values["sensors"]),
                    accuracy=AccuracyConfig(**values["accuracy"]))
    _check_cross_rules(config, where)
    return config


def _printable(name: str) -> str:
    """A key as the message shows it: bare when TOML would write it bare, else quoted."""
    return name if re.fullmatch(r"[A-Za-z0-9_-]+", name) else repr(name)


def _suggest(name: str, allowed: list[str]) -> str:
    same_letters = [a for a in allowed if a.lower() == name.lower()]
    close = same_letters or difflib.get_close_matches(name, allowed, n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return f"allowed: {', '.join(allowed)}{hint}"


def _check_against_schema(raw: dict[str, Any], where: str) -> dict[str, dict[str, Any]]:
    if not isinstance(raw, dict):
        raise UserError(f"{where}: the configuration must be a table of sections")
    for section in raw:
        if section not in SCHEMA:
            raise UserError(
                f"{where}: unknown section [{_printable(section)}]; "
                f"{_suggest(section, list(SCHEMA))}"
            )
    values: dict[str, dict[str, Any]] = {}
    for section, keys in SCHEMA.items():
        given = raw.get(section, {})
        if not isinstance(given, dict):
            raise UserError(f"{where}: [{section}] must be a table of keys, not {given!r}")
        for key in given:
            if key not in keys:
                raise UserError(
                    f"{where}: unknown key {section}.{_printable(key)}; {_suggest(key, list(keys))}"
                )
        values[section] = {
            key: _check_value(f"{section}.{key}", given.get(key, spec.default), spec, where)
            for key, spec in keys.items()
        }
    return values


def _number(label: str, value: Any, where: str, spec: Key) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise UserError(f"{where}: {label} = {value!r} is not a number; a finite number is needed")
    if isinstance(value, int) and abs(value) > sys.float_info.max:
        raise UserError(f"{where}: {label} = an integer of {len(str(abs(value)))} digits does "
                        "not fit a double; a finite number is needed")
    if not math.isfinite(value):
        raise UserError(f"{where}: {label} = {value} is not finite; a finite number is needed")
    if spec.positive and value <= 0:
        raise UserError(f"{where}: {label} = {value} must be > 0; allowed: "
                        f"{allowed_magnitudes(spec, markdown=False)} {spec.unit}"
                        .removesuffix(" -"))
    if spec.nonnegative and value < 0:
        raise UserError(f"{where}: {label} = {value} must be >= 0; allowed: "
                        f"{allowed_magnitudes(spec, markdown=False)} {spec.unit}")
    if spec.limits is not None and value != 0:
        low, high = spec.limits
        if not low <= abs(value) <= high:
            raise UserError(f"{where}: {label} = {value:g} is outside what the targets compute "
                            f"safely; allowed: {allowed_magnitudes(spec, markdown=False)} "
                            f"{spec.unit}".removesuffix(" -"))
    return float(value)


def _check_value(label: str, value: Any, spec: Key, where: str) -> Any:
    if spec.kind == "number":
        return _number(label, value, where, spec)
    if spec.kind == "optional_number":
        return None if value is None else _number(label, value, where, spec)
    if spec.kind in ("numbers", "optional_numbers"):
        if value is None and spec.kind == "optional_numbers":
            return None
        if not isinstance(value, list | tuple) or not value:
            raise UserError(f"{where}: {label} = {value!r} must be a non-empty list of numbers")
        return tuple(
            _number(f"{label}[{i}]", v, where, spec) for i, v in enumerate(value)
        )
    if spec.kind in ("range", "optional_range"):
        if value is None and spec.kind == "optional_range":
            return None
        if not isinstance(value, list | tuple) or len(value) != 2:
            raise UserError(f"{where}: {label} = {value!r} must be a list [min, max]")
        low, high = (_number(f"{label}[{i}]", v, where, spec) for i, v in enumerate(value))
        if not low < high:
            raise UserError(f"{where}: {label} = [{low}, {high}]: min must be below max")
        return (low, high)
    if spec.kind == "choice":
        if value not in spec.choices:
            raise UserError(
                f"{where}: {label} = {value!r} is not a known choice; "
                f"{_suggest(str(value), list(spec.choices))}"
            )
        return value
    if spec.kind == "name":
        return check_name(label, value, where)
    if spec.kind == "count_map":
        return None if value is None else _count_map(label, value, spec, where)
    raise AssertionError(f"schema kind {spec.kind!r} has no check")


def _count_map(label: str, value: Any, spec: Key, where: str) -> CountMap:
    """A table `counts = [c0, c1]`, `value = [v0, v1]`: two distinct integer words, and two
    finite values that increase with them (the word range is checked with sensors.word)."""
    if not isinstance(value, dict) or set(value) != {"counts", "value"}:
        shown = sorted(value) if isinstance(value, dict) else repr(value)
        raise UserError(f"{where}: {label} = {shown} must be a table of the keys counts and "
                        f"value, e.g. [{label}] counts = [13107, 65535], value = [0, 25e6]")
    counts, values = value["counts"], value["value"]
    if (not isinstance(counts, list) or len(counts) != 2
            or any(isinstance(c, bool) or not isinstance(c, int) for c in counts)):
        raise UserError(f"{where}: {label}.counts = {counts!r} must be a list of two integer "
                        "words [c0, c1]")
    if counts[0] == counts[1]:
        raise UserError(f"{where}: {label}.counts = {counts!r}: the two counts must differ "
                        "(two points make the map)")
    if not isinstance(values, list) or len(values) != 2:
        raise UserError(f"{where}: {label}.value = {values!r} must be a list [v0, v1] of the "
                        f"values, in {spec.unit}, that the two counts read")
    number = Key("number", None, spec.unit, "")
    v0, v1 = (_number(f"{label}.value[{i}]", v, where, number) for i, v in enumerate(values))
    if (v1 - v0) / (counts[1] - counts[0]) <= 0.0:
        raise UserError(f"{where}: {label}: value = [{v0:g}, {v1:g}] at counts = "
                        f"{counts!r} does not increase with the count; allowed: a map whose "
                        "value increases with the count (an inverted sensor: swap the points' "
                        "wiring or sign before the step)")
    return CountMap((counts[0], counts[1]), (v0, v1))


def _resolve_sta(values: dict[str, Any]) -> StaConfig:
    k2 = values["k2"] if values["k2"] is not None else STA_K2_PER_L * values["L"]
    k1 = values["k1"] if values["k1"] is not None else STA_K1_PER_SQRT_K2 * math.sqrt(k2)
    return StaConfig(name=values["name"], L=values["L"], k1=k1, k2=k2)


def _resolve_hosm(values: dict[str, Any], where: str) -> HosmConfig:
    order = values["order"]
    if order != int(order) or order < 3:
        raise UserError(
            f"{where}: hosm.order = {order:g}: allowed: an integer >= 3 (N = 2 has no "
            "acceleration state and is not a load estimator)"
        )
    order = int(order)
    if order > 8:
        raise UserError(f"{where}: hosm.order = {order}: allowed: 3 to 8")
    gains = values["gains"] if values["gains"] is not None else binomial_gains(order)
    if len(gains) != order:
        raise UserError(
            f"{where}: hosm.gains has {len(gains)} values; hosm.order = {order} needs {order}"
        )
    pressure_order = values["pressure_filter_order"]
    if pressure_order not in (0, 1, 2):
        raise UserError(f"{where}: hosm.pressure_filter_order = {pressure_order:g}: allowed: 0 "
                        "(no pressure low-pass), 1 or 2")
    if pressure_order and values["filter"] != "inertia":
        raise UserError(f"{where}: hosm.pressure_filter_order = {pressure_order:g} needs "
                        "hosm.filter = \"inertia\" (with \"estimate\", G already filters u)")
    if pressure_order and values["pressure_cutoff"] is None:
        raise UserError(f"{where}: hosm.pressure_filter_order = {pressure_order:g} needs "
                        "hosm.pressure_cutoff, the low-pass's cut-off in rad/s")
    return HosmConfig(values["name"], order, values["L"], tuple(gains), values["discretisation"],
                      values["filter"], int(pressure_order), values["pressure_cutoff"])


def _resolve_actuator(values: dict[str, Any], plant: PlantParams, friction: FrictionParams,
                      where: str) -> ActuatorConfig:
    """w0,h and zeta_h as given, else from the oil data (eqs. 21-22: the hydraulic spring
    4 beta A^2 / volume against the mass, damped by the viscous friction), else the paper's."""
    beta, volume = values["beta"], values["volume"]
    if (beta is None) != (volume is None):
        raise UserError(f"{where}: actuator.beta and actuator.volume come together (eqs. "
                        "21-22 need both); give both or neither")
    omega_h, zeta_h = values["omega_h"], values["zeta_h"]
    if beta is not None:
        stiffness = 4.0 * beta * plant.A**2 / volume  # > 0: every factor is within its limits
        derived = SCHEMA["actuator"]
        if omega_h is None:
            omega_h = _number("actuator.omega_h, sqrt(4 beta A^2 / (volume m)) by eq. 21,",
                              math.sqrt(stiffness / plant.m), where, derived["omega_h"])
        if zeta_h is None:
            zeta = abs(friction.sigma) / (2.0 * math.sqrt(stiffness * plant.m))
            if zeta == 0.0:
                raise UserError(f"{where}: friction.sigma = 0 makes eq. 22's hydraulic damping "
                                "zeta_h 0, and an undamped oil column has no time constant; "
                                "give actuator.zeta_h (or actuator.omega_h and zeta_h)")
            zeta_h = _number("actuator.zeta_h, sigma / (2 sqrt(4 beta A^2 m / volume)) by eq. "
                             "22,", zeta, where, derived["zeta_h"])
    return ActuatorConfig(values["omega_v"], values["zeta_v"],
                          omega_h if omega_h is not None else 5873.0,
                          zeta_h if zeta_h is not None else 0.5, values["K_omega"])


def _resolve_ranges(values: dict[str, Any], order: int, actuator: ActuatorConfig,
                    where: str) -> Ranges:
    """The envelope, with the derivative bounds above the acceleration resolved.

    Derived rule: |x^(k+1)| <= |x^(k)| / mu. The load force reaches the piston through the
    servo-valve and the oil column, lags of time constant mu (eqs. 19-22), so the
    acceleration cannot change faster than its own bound over mu, nor the jerk faster than
    its bound over mu, and so on."""
    for key in ("v", "a"):
        low, high = values[key]
        if not low <= 0.0 <= high:
            raise UserError(f"{where}: ranges.{key} = [{low:g}, {high:g}] excludes 0; allowed: "
                            "a range with min <= 0 <= max (the piston can stand still)")
    needed = order - 3
    derivatives = values["derivatives"]
    if derivatives is None:
        mu = chattering(actuator).mu
        bound = max(abs(b) for b in values["a"])
        derivatives = []
        for _ in range(needed):
            bound /= mu
            derivatives.append(bound)
    elif len(derivatives) != needed:
        raise UserError(f"{where}: ranges.derivatives has {len(derivatives)} values; "
                        f"hosm.order = {order} needs {needed} (the bounds of the derivatives "
                        "of x from the 3rd to the order - 1st)")
    return Ranges(**{**values, "derivatives": tuple(float(d) for d in derivatives)})


def _resolve_tune(values: dict[str, Any], where: str) -> TuneConfig:
    order, grid = values["filter_order"], values["L_grid"]
    if order not in (1, 2):
        raise UserError(f"{where}: tune.filter_order = {order:g}: allowed: 1 or 2 (one "
                        "direct-form-I section)")
    if grid != int(grid) or not 5 <= grid <= 1000:
        raise UserError(f"{where}: tune.L_grid = {grid:g}: allowed: an integer from 5 to 1000")
    if values["L_span"] <= 1.0:
        raise UserError(f"{where}: tune.L_span = {values['L_span']:g}: allowed: > 1")
    return TuneConfig(values["cutoff_ratio"], int(order), values["hosm_gains"],
                      values["L_span"], int(grid))


#: The fastest sampling accepted: `--explain` and the bench simulate the scenario library at fs.
MAX_FS = 1.0e5


def _check_cross_rules(config: Config, where: str) -> None:
    fr = config.friction
    if config.fs > MAX_FS:
        raise UserError(f"{where}: sampling.fs = {config.fs:g} Hz: allowed: up to {MAX_FS:g} Hz")
    if fr.Fs < fr.Fc:
        raise UserError(
            f"{where}: friction.Fs = {fr.Fs:g} is below friction.Fc = {fr.Fc:g}; "
            "allowed: Fs >= Fc (stiction is at least the Coulomb level)"
        )
    if config.Ts > fr.tau:
        ratio = config.Ts / fr.tau
        gain = ratio / (1.0 - abs(1.0 - ratio)) if ratio < 2.0 else math.inf
        raise UserError(
            f"{where}: sampling.fs = {config.fs:g} gives Ts = {config.Ts:g} s > friction.tau = "
            f"{fr.tau:g} s: the forward-Euler frictional lag f += (Ts/tau) (target - f) has "
            f"its pole 1 - Ts/tau = {1.0 - ratio:.3g} below 0, so f overshoots its target "
            "every step with the sign alternating, and errors pass through it amplified "
            + (f"{gain:.3g} times (its l1 gain (Ts/tau) / (2 - Ts/tau), 1 for Ts <= tau)"
               if ratio < 2.0 else "without bound (unstable: Ts >= 2 tau)")
            + f"; allowed: fs >= 1/tau = {1.0 / fr.tau:g} Hz, or tau >= Ts")
    cutoff = config.hosm.pressure_cutoff
    if config.hosm.pressure_filter_order and not cutoff < math.pi * config.fs:
        raise UserError(f"{where}: hosm.pressure_cutoff = {cutoff:g} rad/s is not below the "
                        f"Nyquist frequency pi fs = {math.pi * config.fs:.6g} rad/s; allowed: "
                        "a lower cut-off")
    check_pair({"sta.name": config.sta.name, "hosm.name": config.hosm.name}, where)
    _check_sensors(config, where)
    if config.sensors.counts:
        _check_counts(config, where)
    _check_filter(config.filter, where)


def _resolve_sensors(values: dict[str, Any]) -> SensorConfig:
    """The sensors; the maps kept only in counts mode (in SI they say nothing)."""
    if values["input"] != "counts":
        values = {**values, "x": None, "p_r": None, "p_l": None}
    return SensorConfig(**values)


def _check_counts(config: Config, where: str) -> None:
    """In counts mode: every input has a map, its counts inside the word range, and the
    word range reads the whole declared range; the stroke's count no finer than the
    resolution the design assumes."""
    sensors = config.sensors
    low_word, high_word = WORDS[sensors.word]
    for name in ("x", "p_r", "p_l"):
        found = getattr(sensors, name)
        if found is None:
            raise UserError(f"{where}: sensors.input = \"counts\" needs sensors.{name}, the "
                            f"map of its words to SI: [sensors.{name}] counts = [c0, c1], "
                            "value = [v0, v1]")
        for count in found.counts:
            if not low_word <= count <= high_word:
                raise UserError(f"{where}: sensors.{name}.counts = {list(found.counts)}: "
                                f"{count} is outside sensors.word = \"{sensors.word}\"; "
                                f"allowed: {low_word} to {high_word}")
        low, high = getattr(config.ranges, name)
        reads = (found.value_of(low_word), found.value_of(high_word))
        unit = SCHEMA["sensors"][name].unit
        if not (reads[0] <= low and high <= reads[1]):
            raise UserError(f"{where}: sensors.{name} reads [{reads[0]:.6g}, {reads[1]:.6g}] "
                            f"{unit} over the {sensors.word} words, not all of ranges.{name} "
                            f"= [{low:g}, {high:g}] {unit}; allowed: a map whose word range "
                            "covers the declared range")
    # sensors.x_resolution is at least a count and at most 1/256 of the stroke
    # (`_check_sensors`): so the stroke has at least 256 counts.
    step = sensors.map_of("x").scale
    if sensors.x_resolution < step * (1.0 - 1e-12):
        raise UserError(f"{where}: sensors.x_resolution = {sensors.x_resolution:g} m is finer "
                        f"than a count of sensors.x ({step:.6g} m), which the step cannot "
                        "see; allowed: at least one count (the standstill band and travel "
                        f"derive from it): set sensors.x_resolution = {step:.10g}")


#: The coarsest stroke sensor accepted: this many steps over the declared stroke range.
MIN_STROKE_STEPS = 256


def _check_sensors(config: Config, where: str) -> None:
    """A stroke sensor of fewer than MIN_STROKE_STEPS steps over the stroke (8 bits) cannot
    feed a differentiator: each step is a velocity impulse of step/Ts."""
    low, high = config.ranges.x
    step = config.sensors.x_resolution
    if step * MIN_STROKE_STEPS > high - low:
        raise UserError(f"{where}: sensors.x_resolution = {step:g} m gives "
                        f"{(high - low) / step:.3g} steps over ranges.x = [{low:g}, {high:g}] "
                        f"m; allowed: at most {(high - low) / MIN_STROKE_STEPS:g} m (at least "
                        f"{MIN_STROKE_STEPS} steps, 8 bits)")


def _check_filter(filt: FilterConfig, where: str) -> None:
    num = np.trim_zeros(np.asarray(filt.numerator), "f")
    den = np.asarray(filt.denominator)
    if den[0] == 0.0:
        raise UserError(f"{where}: filter.denominator starts with 0; the leading coefficient "
                        "must be nonzero")
    if not 1 <= len(den) - 1 <= 2:
        raise UserError(
            f"{where}: filter.denominator = {list(filt.denominator)} is of order {len(den) - 1}; "
            "allowed: order 1 or 2 (one direct-form-I section)"
        )
    if len(num) > len(den):
        raise UserError(f"{where}: filter.numerator = {list(filt.numerator)} is of higher order "
                        "than the denominator; allowed: a proper G(s)")
    poles = np.roots(den)
    if np.any(poles.real >= 0.0):
        raise UserError(
            f"{where}: filter.denominator = {list(filt.denominator)} has poles "
            f"{', '.join(f'{p:.4g}' for p in poles)}; allowed: all poles in the open left "
            "half-plane (a stable filter)"
        )
    dc_gain = float(num[-1] / den[-1]) if len(num) else 0.0
    if abs(dc_gain - 1.0) > 1e-9:
        raise UserError(
            f"{where}: the filter's DC gain numerator[-1]/denominator[-1] = {dc_gain:.6g}; "
            "allowed: 1 (the filter must pass the steady load unchanged)"
        )


__all__ = [
    "COUNT_UNITS",
    "AccuracyConfig",
    "ActuatorConfig",
    "Config",
    "CountMap",
    "FilterConfig",
    "FrictionParams",
    "HosmConfig",
    "PlantParams",
    "Q31Config",
    "Ranges",
    "SensorConfig",
    "StaConfig",
    "StandstillConfig",
    "TuneConfig",
    "UserError",
    "config_from_dict",
    "load_config",
    "read_toml",
]
