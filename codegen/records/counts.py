"""SI recordings as the sensors' words (sensors.input = "counts", docs/sensors.md): what
verify, simulate and the test benches feed a step that takes counts."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from codegen.config import Config, CountMap
from codegen.config.schema import WORDS
from codegen.io_contract import INPUT_NAMES
from codegen.records.scenario import Scenario


def to_counts(values: np.ndarray, found: CountMap, word: str) -> np.ndarray:
    """The word a sensor of map `found` gives for each value: the nearest count, clamped to
    the word's range (as the sensor saturates); a NaN stays NaN, for the float targets'
    check of non-finite inputs."""
    low, high = WORDS[word]
    counts = np.floor((np.asarray(values, dtype=np.float64) - found.offset) / found.scale + 0.5)
    return np.clip(counts, low, high)


def step_inputs(config: Config, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The inputs as the generated step takes them: SI as they are, or each as its
    sensor's counts (float64 arrays of whole numbers)."""
    if not config.sensors.counts:
        return inputs
    return {name: to_counts(values, config.sensors.map_of(name), config.sensors.word)
            if name in INPUT_NAMES else values for name, values in inputs.items()}


def in_step_units(config: Config, data: Scenario) -> Scenario:
    """The scenario with its inputs as the step takes them (the truth stays SI)."""
    if not config.sensors.counts:
        return data
    converted = step_inputs(config, data.inputs())
    return replace(data, x=converted["x"], p_r=converted["p_r"], p_l=converted["p_l"])
