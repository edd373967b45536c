"""Sensor grades for tests and the bench: the stroke sensors a machine is sold with.

A grade is a B-bit stroke sensor over the configuration's declared stroke (`ranges.x`) with
"matching noise", an RMS noise of a quarter of its step (a sensor whose last bit is worth
reading: the issue's 12 bits over 0.5 m, 122 um steps with 30 um noise); the pressure
sensors stay as configured.
"""

from __future__ import annotations

from dataclasses import replace

from codegen.config import Config, SensorConfig

#: The stroke sensor's RMS noise over its step for a grade with matching noise.
MATCHING_NOISE = 0.25
#: The grades the standstill rule is checked and measured on, bits over the stroke.
GRADES = (12, 14, 16, 18)


def stroke_grade(config: Config, bits: int) -> SensorConfig:
    """`config`'s sensors with a `bits`-bit stroke sensor over ranges.x and matching noise."""
    low, high = config.ranges.x
    step = (high - low) / 2.0**bits
    return replace(config.sensors, x_resolution=step, x_noise=MATCHING_NOISE * step)


def with_grade(config: Config, bits: int) -> Config:
    """`config` fitted with that grade (so that what derives from the sensors follows)."""
    return replace(config, sensors=stroke_grade(config, bits))
