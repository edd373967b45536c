"""The configuration schema: every key, its default (paper Table 1, docs/semantics.md), unit
and rule.

The schema is data, so that the defaults, the validation and the reference table of
docs/configuration.md (codegen/config/reference_doc.py) all come from this one place.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Key:
    """One configuration key: its kind, default, unit and a one-line meaning."""

    # one of: number, optional_number, numbers, optional_numbers, choice, name, range,
    # optional_range, count_map (a table of two integer words and the values they read)
    kind: str
    default: Any
    unit: str
    meaning: str
    choices: tuple[str, ...] = ()
    positive: bool = False
    #: a magnitude that cannot be negative (a noise RMS): 0 or within the limits
    nonnegative: bool = False
    #: (smallest nonzero, largest) magnitude of a number, in the key's unit: what every
    #: target computes without overflow, underflow or subnormals (docs/configuration.md)
    limits: tuple[float, float] | None = None


#: The raw words sensors.word names: (smallest, largest) count of each.
WORDS: dict[str, tuple[int, int]] = {
    "uint12": (0, 2**12 - 1),
    "uint16": (0, 2**16 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint24": (0, 2**24 - 1),
    "int24": (-(2**23), 2**23 - 1),
}
WORD_TYPES = tuple(WORDS)

SCHEMA: dict[str, dict[str, Key]] = {
    "plant": {
        "m": Key("number", 1.7, "kg", "lumped moving mass", positive=True, limits=(1e-4, 1e6)),
        "A": Key("number", 0.0013, "m^2", "piston area, full side", positive=True,
                 limits=(1e-7, 10.0)),
        "n": Key("number", 0.585, "-", "rod-side area ratio", positive=True, limits=(1e-3, 1.0)),
    },
    "friction": {
        "Fc": Key("number", 135.0, "N", "Coulomb friction level", positive=True,
                  limits=(1e-6, 1e7)),
        "Fs": Key("number", 360.0, "N", "stiction level, Fs >= Fc", positive=True,
                  limits=(1e-6, 1e7)),
        "V": Key("number", 0.006, "m/s", "Stribeck velocity", positive=True, limits=(1e-6, 10.0)),
        "delta": Key("number", 1.5, "-", "Stribeck shape factor", positive=True,
                     limits=(0.1, 10.0)),
        "s": Key("number", 150.0, "1/m", "presliding scaling", positive=True, limits=(1e-3, 1e7)),
        "sigma": Key("number", 350.0, "N*s/m", "viscous coefficient", limits=(1e-6, 1e8)),
        "alpha": Key("number", 3.0, "N*s", "presliding damping", limits=(1e-6, 1e6)),
        "tau": Key("number", 0.005, "s", "frictional lag; at least Ts = 1/sampling.fs, where "
                   "its forward-Euler step stays monotone", positive=True, limits=(1e-6, 100.0)),
        "standstill": Key("choice", "paper", "-", "the friction machine at rest: the paper's "
                          "semantics, or hold it (direction, presliding, the stiction "
                          "level) while the measured stroke rests, with the direction "
                          "and the presliding taken from the measured stroke",
                          choices=("paper", "hold")),
        "standstill_band": Key("optional_number", None, "m/s", "velocity band of standstill = "
                               "\"hold\", for both estimators (it sizes the rest window); "
                               "default per estimator: STA "
                               "2.5 k2 Ts, HOSM 5 Ts k2 L^(2/N) eps^((N-2)/N) with eps = "
                               "sqrt(12) e, e the stroke reading's RMS error from [sensors] "
                               "(e^2 = x_noise^2 + x_resolution^2 / 12), each at most "
                               "friction.V",
                               positive=True, limits=(1e-9, 10.0)),
        "standstill_travel": Key("optional_number", None, "m", "standstill = \"hold\": the "
                                 "piston rests once the stroke x_bar stays within this travel "
                                 "for travel / (b Ts) samples (at least 2), b the finer band "
                                 "of the two estimators; the stroke turns (a reversal) once "
                                 "back by more than it from its extreme; default 10 e, e as "
                                 "for the band; on a coarse stroke sensor (10 e s > 1 %) "
                                 "x_bar += (x - x_bar) / 4, the travel 10 e sqrt(1/7) and the "
                                 "window 3 travel / (b Ts), else x_bar = x; keep it above the "
                                 "stroke sensor's noise",
                                 positive=True, limits=(1e-9, 1e3)),
    },
    "sensors": {
        "x_resolution": Key("number", 1.0e-6, "m", "stroke sensor's step (LSB): 18 bits over "
                            "0.25 m by default; the standstill band and travel, tune's "
                            "predictions and the simulated recordings follow from it",
                            positive=True, limits=(1e-9, 1.0)),
        "x_noise": Key("number", 0.3e-6, "m", "stroke sensor's noise, RMS, before its "
                       "quantisation", nonnegative=True, limits=(1e-12, 1.0)),
        "p_resolution": Key("number", 25.0e6 / 65536, "Pa", "pressure sensors' step (LSB): "
                            "16 bits over 25 MPa by default", positive=True,
                            limits=(1e-3, 1e8)),
        "p_noise": Key("number", 1.5e3, "Pa", "pressure sensors' noise, RMS, before their "
                       "quantisation", nonnegative=True, limits=(1e-6, 1e9)),
        "input": Key("choice", "si", "-", "what the step's inputs are: values in SI units, "
                     "or the sensors' raw words, mapped to SI by sensors.x, sensors.p_r and "
                     "sensors.p_l and folded into the generated constants (docs/sensors.md)",
                     choices=("si", "counts")),
        "word": Key("choice", "uint16", "-", "input = \"counts\": the raw words' type, "
                    "the range every count of the maps lies in", choices=WORD_TYPES),
        "x": Key("count_map", None, "m", "input = \"counts\": the stroke sensor's map, a "
                 "table `counts = [c0, c1]`, `value = [v0, v1]`: two distinct integer words "
                 "and the strokes they read, the value increasing with the count; the word "
                 "range must read all of ranges.x, and sensors.x_resolution be at least one "
                 "count"),
        "p_r": Key("count_map", None, "Pa", "input = \"counts\": the full-side pressure "
                   "sensor's map, likewise (e.g. a 4-20 mA transmitter on a 16-bit ADC: "
                   "counts = [13107, 65535], value = [0, 25e6]); the word range must read "
                   "all of ranges.p_r"),
        "p_l": Key("count_map", None, "Pa", "input = \"counts\": the rod-side pressure "
                   "sensor's map, likewise for ranges.p_l"),
    },
    "accuracy": {
        "force_rms": Key("optional_number", None, "N", "required RMS of the force estimate's "
                         "error against the true load; simulate and tune report against it, "
                         "verify fails a recording with truth or a duty cycle that misses it",
                         positive=True, limits=(1e-6, 1e10)),
        "force_max": Key("optional_number", None, "N", "required largest force error (after "
                         "the start-up second), likewise", positive=True,
                         limits=(1e-6, 1e10)),
        "holding_rms": Key("optional_number", None, "N", "required RMS of the force error "
                           "while the piston holds (true v = 0), likewise", positive=True,
                           limits=(1e-6, 1e10)),
    },
    "sampling": {
        "fs": Key("number", 2000.0, "Hz", "sampling rate, Ts = 1/fs", positive=True,
                  limits=(1.0, 1e5)),
    },
    "sta": {
        "name": Key("name", "sta_observer", "-",
                    "name of the STA estimator in every target (C prefix, ST block, files)"),
        "L": Key("number", 3.1, "m/s^2", "bound of the acceleration x'' (eq. 10)", positive=True,
                 limits=(1e-6, 1e6)),
        "k1": Key("optional_number", None, "m^(1/2)/s",
                  "STA gain k1; default 2.028*sqrt(k2) (eq. 10)", positive=True,
                  limits=(1e-6, 1e6)),
        "k2": Key("optional_number", None, "m/s^2", "STA gain k2; default 1.1*L (eq. 10)",
                  positive=True, limits=(1e-6, 1e6)),
    },
    "hosm": {
        "name": Key("name", "hosm_observer", "-",
                    "name of the HOSM estimator in every target (C prefix, ST block, files)"),
        "order": Key("number", 4, "-", "number of differentiator states N = r + 1, N >= 3"),
        "L": Key("number", 1040.0, "m/s^N", "bound of the N-th derivative of x (eq. 24)",
                 positive=True, limits=(1e-6, 1e12)),
        "gains": Key("optional_numbers", None, "-",
                     "k1..kN; default C(N,i)*1.1^(i/N) rounded to 0.1 (the paper's 4.1, 6.3, "
                     "4.3, 1.1 for N = 4)", positive=True, limits=(1e-3, 1e3)),
        "discretisation": Key("choice", "euler", "-",
                              "forward Euler (the paper's) or Livne-Levant",
                              choices=("euler", "livne-levant")),
        "filter": Key("choice", "estimate", "-", "what G filters: the whole estimate u - f - m a "
                      "(eq. 29) or only the inertial term m a, with u as measured",
                      choices=("estimate", "inertia")),
        "pressure_filter_order": Key("number", 0, "-", "order of a Butterworth low-pass on u "
                                     "with filter = \"inertia\": 0 (none), 1 or 2"),
        "pressure_cutoff": Key("optional_number", None, "rad/s", "cut-off of that low-pass; "
                               "needed when pressure_filter_order > 0", positive=True,
                               limits=(1e-3, 1e7)),
    },
    "filter": {
        "numerator": Key("numbers", (0.002, 4.28, 8775.0), "-",
                         "G(s) numerator, highest power of s first (eq. 23)",
                         limits=(1e-30, 1e30)),
        "denominator": Key("numbers", (1.0, 132.4, 8775.0), "-",
                           "G(s) denominator, highest power of s first (eq. 23)",
                           limits=(1e-30, 1e30)),
        "discretisation": Key("choice", "tustin", "-", "bilinear (Tustin, no prewarping) or "
                              "zero-order hold", choices=("tustin", "zoh")),
    },
    "q31": {
        "rounding": Key("choice", "nearest", "-", "how every right shift of the q31 target "
                        "rounds", choices=("nearest", "floor")),
        "margin": Key("number", 0.5, "-", "differentiator state ranges: the envelope widened "
                      "by this fraction of its size, for the estimate's transients",
                      positive=True, limits=(1e-3, 10.0)),
    },
    "actuator": {
        "omega_v": Key("number", 125.7, "rad/s", "servo-valve natural frequency w0,v (eq. 19)",
                       positive=True, limits=(1e-2, 1e6)),
        "zeta_v": Key("number", 0.8, "-", "servo-valve damping ratio (eq. 19)", positive=True,
                      limits=(1e-3, 100.0)),
        "omega_h": Key("optional_number", None, "rad/s",
                       "hydraulic natural frequency w0,h; default 5873, or sqrt(4 beta A^2 / "
                       "(volume m)) when beta and volume are given (eq. 21)", positive=True,
                       limits=(1e-2, 1e6)),
        "zeta_h": Key("optional_number", None, "-",
                      "hydraulic damping ratio; default 0.5, or sigma/(4 A) sqrt(volume / "
                      "(beta m)) when beta and volume are given (eq. 22)", positive=True,
                      limits=(1e-3, 100.0)),
        "beta": Key("optional_number", None, "Pa", "oil bulk modulus, for eqs. 21-22",
                    positive=True, limits=(1e5, 1e11)),
        "volume": Key("optional_number", None, "m^3", "oil volume of both chambers (Omega), "
                      "for eqs. 21-22", positive=True,
                      limits=(1e-9, 10.0)),
        "K_omega": Key("number", 0.7071, "-", "chattering frequency w_c = K_omega / mu "
                       "(eq. 18); 0.7071 gives the paper's 71.1 rad/s", positive=True,
                       limits=(1e-3, 1e3)),
    },
    "tune": {
        "cutoff_ratio": Key("number", 1.32, "-", "cut-off of the designed Butterworth low-pass "
                            "over w_c (1.32 places it where eq. 23 has its poles)",
                            positive=True, limits=(1e-3, 1e3)),
        "filter_order": Key("number", 2, "-", "order of the designed Butterworth low-pass, "
                            "1 or 2"),
        "hosm_gains": Key("choice", "binomial", "-", "HOSM gains tune writes: the paper's "
                          "C(N,i)*1.1^(i/N) or Levant's table", choices=("binomial", "levant")),
        "L_span": Key("number", 100.0, "-", "the L search covers [L / L_span, L * L_span] "
                      "around the configured L, on a log scale", positive=True,
                      limits=(1.0, 1e6)),
        "L_grid": Key("number", 50, "-", "points of the L cost curve"),
    },
    "ranges": {
        "x": Key("range", (0.0, 0.25), "m", "declared stroke range; inputs outside are clamped",
                 limits=(1e-9, 1e3)),
        "p_r": Key("range", (0.0, 25.0e6), "Pa", "declared full-side chamber pressure range",
                   limits=(1e-3, 1e10)),
        "p_l": Key("range", (0.0, 25.0e6), "Pa", "declared rod-side chamber pressure range",
                   limits=(1e-3, 1e10)),
        "v": Key("range", (-1.0, 1.0), "m/s", "piston velocity envelope; must contain 0",
                 limits=(1e-9, 1e3)),
        "a": Key("range", (-10.0, 10.0), "m/s^2", "piston acceleration envelope; must "
                 "contain 0", limits=(1e-9, 1e6)),
        "derivatives": Key("optional_numbers", None, "m/s^k",
                           "bounds of the 3rd, 4th, ... derivative of x for the HOSM states "
                           "above the acceleration (hosm.order - 3 values); default each the "
                           "one below over the actuator time constant mu (eqs. 19-22)",
                           positive=True, limits=(1e-9, 1e30)),
        "F": Key("optional_range", None, "N", "load-force envelope the estimate may report; "
                 "default the hydraulic force of the pressure ranges, widened by the friction "
                 "bound and m*a", limits=(1e-6, 1e10)),
    },
}


def _shown(value: Any, kind: str = "") -> str:
    if value is None:
        return "none" if kind == "count_map" else "derived"
    if isinstance(value, tuple):
        return "[" + ", ".join(f"{v:g}" for v in value) + "]"
    if isinstance(value, str):
        return f'"{value}"'
    return f"{value:g}"


def allowed_magnitudes(spec: Key, markdown: bool = True) -> str:
    """The limits of a key as docs/configuration.md's table (markdown) and the refusal message
    say them."""
    if spec.limits is None:
        return "-"
    low, high = spec.limits
    span = f"{low:g} to {high:g}"
    if spec.positive:
        return span
    if spec.nonnegative:
        return f"0 or {span}"
    bars = "\\|" if markdown else "|"
    return f"0 or {bars}value{bars} {span}"


def reference_table() -> str:
    """The Markdown table of every key that docs/configuration.md carries (a test keeps them
    equal)."""
    rows = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for section, keys in SCHEMA.items():
        for name, spec in keys.items():
            choices = f" (`{'`, `'.join(spec.choices)}`)" if spec.choices else ""
            rows.append(f"| `{section}.{name}` | {_shown(spec.default, spec.kind)} | {spec.unit} | "
                        f"{allowed_magnitudes(spec)} | {spec.meaning}{choices} |")
    return "\n".join(rows)
