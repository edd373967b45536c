"""Sensor words (sensors.input = "counts", docs/sensors.md): the estimators built on the
sensors' raw words, with each count map folded into the model's constants.

The stroke enters the differentiator as a count: a change of the length unit to one count
of the stroke sensor (and its origin to the count 0), exact for every equation of the model,
since each is homogeneous in length: the STA's gains become k1 / sqrt(s), k2 / s and its
bound L / s, HOSM's L / s, the friction's V / s, s_fr s and sigma s, the mass m s, every
velocity and length bound over s. So no operation of the step converts the stroke; the
velocity and the acceleration come out in counts/s and counts/s^2, which the header's
<NAME>_<OUTPUT>_TO_SI macros convert. The pressures enter u = A (p_r - n p_l) expanded,
A s_r c_r - A n s_l c_l + A (o_r - n o_l): their scales fold into the two products u already
has, their offsets into one constant.
"""

from __future__ import annotations

import functools
import math
from dataclasses import replace

import sympy as sp

from codegen.config import COUNT_UNITS, Config, CountMap
from codegen.model.blocks import INPUT_NAMES, Block

#: The outputs whose unit has the stroke's length in it, and the power of it.
LENGTH_OUTPUTS = {"velocity": 1, "acceleration": 1}


def count_ranges(config: Config) -> dict[str, tuple[float, float]]:
    """The declared range of each input as the step sees it: SI, or in counts the (real)
    counts that read the declared range's ends."""
    if not config.sensors.counts or config.sensors.input == COUNT_UNITS:
        return {name: getattr(config.ranges, name) for name in INPUT_NAMES}
    ends = {name: getattr(config.ranges, name) for name in INPUT_NAMES}
    return {name: (config.sensors.map_of(name).count_of(low),
                   config.sensors.map_of(name).count_of(high))
            for name, (low, high) in ends.items()}


def output_scale(config: Config, name: str) -> float:
    """SI units of output `name` per unit the step gives it in: 1, or for the velocity and
    the acceleration in counts mode the stroke's count, m."""
    if not config.sensors.counts or name not in LENGTH_OUTPUTS:
        return 1.0
    return config.sensors.map_of("x").scale ** LENGTH_OUTPUTS[name]


@functools.lru_cache(maxsize=16)
def in_count_units(config: Config) -> Config:
    """The configuration in the step's units: in counts mode the length unit one count of
    the stroke sensor and its origin the count 0 (the pressures' ranges in counts too; u
    maps them, `hydraulic_force_of_counts`); in SI the configuration itself."""
    if not config.sensors.counts or config.sensors.input == COUNT_UNITS:
        return config
    s = config.sensors.map_of("x").scale
    fr, st, hc, rg, sn = config.friction, config.sta, config.hosm, config.ranges, config.sensors
    ranges = count_ranges(config)
    return replace(
        config,
        plant=replace(config.plant, m=config.plant.m * s),
        friction=replace(fr, V=fr.V / s, s=fr.s * s, sigma=fr.sigma * s),
        standstill=replace(config.standstill,
                           band=None if config.standstill.band is None
                           else config.standstill.band / s,
                           travel=None if config.standstill.travel is None
                           else config.standstill.travel / s),
        sensors=replace(sn, input=COUNT_UNITS, x_resolution=sn.x_resolution / s,
                        x_noise=sn.x_noise / s),
        sta=replace(st, L=st.L / s, k1=st.k1 / math.sqrt(s), k2=st.k2 / s),
        hosm=replace(hc, L=hc.L / s),
        ranges=replace(rg, x=ranges["x"], p_r=ranges["p_r"], p_l=ranges["p_l"],
                       v=(rg.v[0] / s, rg.v[1] / s), a=(rg.a[0] / s, rg.a[1] / s),
                       derivatives=tuple(d / s for d in rg.derivatives)),
    )


def hydraulic_force_of_counts(blk: Block, A: sp.Expr, n: sp.Expr, maps: tuple[CountMap, CountMap],
                              c_r: sp.Expr, c_l: sp.Expr) -> sp.Expr:
    """u = A (p_r - n p_l) of the pressures' counts, expanded so that each scale folds into
    the product u has anyway and both offsets into one constant."""
    (s_r, o_r), (s_l, o_l) = ((blk.parameter(f"s_{name}", m.scale),
                               blk.parameter(f"o_{name}", m.offset))
                              for name, m in zip(("p_r", "p_l"), maps, strict=True))
    return A * s_r * c_r - A * n * s_l * c_l + A * (o_r - n * o_l)


def folding_notes(config: Config, offset_rounding: float | None) -> list[str]:
    """What the header says of the sensor words: each map, where it went, and the one
    rounding the folding can add, that of the pressures' offset constant A (o_r - n o_l) in
    the target's number format (`offset_rounding`, N; None where the maps have no offset)."""
    if not config.sensors.counts:
        return []
    sn = config.sensors
    lines = [f"Sensor words (sensors.input = \"counts\", sensors.word = {sn.word}, "
             "docs/sensors.md): the step takes the raw counts; no operation converts them."]
    for name in INPUT_NAMES:
        found = sn.map_of(name)
        sign = "-" if found.offset < 0 else "+"
        lines.append(f"  {name} = {found.scale:.10g} count {sign} {abs(found.offset):.10g} "
                     f"(counts {list(found.counts)} read [{found.value[0]:g}, "
                     f"{found.value[1]:g}])")
    lines += [
        "  x: the length unit is one count and its origin count 0: k1/sqrt(s), k2/s, L/s,",
        "  m s, V/s, s_fr s, sigma s and every length bound are the constants; velocity and",
        "  acceleration come out in counts/s and counts/s^2 (the _TO_SI macros). Exact: each",
        "  constant is rounded once, as the SI design's own.",
        "  p_r, p_l: u = A s_r p_r - A n s_l p_l + A (o_r - n o_l): the scales in the two",
        "  products u has anyway, the offsets in one constant.",
    ]
    if offset_rounding is None:
        lines.append("  The maps have no offset in u: the folding adds no rounding.")
    elif offset_rounding == 0.0:
        lines.append("  That constant is exact in its format: the folding adds no rounding.")
    else:
        lines.append(f"  Not exact: that constant is rounded to its format, "
                     f"{offset_rounding:.3g} N off; every force estimate carries this bias "
                     "(the folding's one extra rounding).")
    return lines


def offset_constant(config: Config) -> float | None:
    """A (o_r - n o_l), N: the constant the pressures' offsets fold into (None: none)."""
    if not config.sensors.counts:
        return None
    o_r, o_l = (config.sensors.map_of(n).offset for n in ("p_r", "p_l"))
    value = config.plant.A * (o_r - config.plant.n * o_l)
    return value if value != 0.0 else None
