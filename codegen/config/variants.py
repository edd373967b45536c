"""The configuration with the variants beyond the paper switched off: what `simulate --paper`
overlays and the bench's variants compare against."""

from __future__ import annotations

from dataclasses import replace

from codegen.config import Config


def paper_semantics(config: Config) -> Config:
    """`config` with every variant of issue 14 switched off: the paper's friction at rest,
    eq. (29)'s filter on the estimate, no pressure filter."""
    return replace(config, standstill=replace(config.standstill, mode="paper"),
                   hosm=replace(config.hosm, filter="estimate", pressure_filter_order=0,
                                pressure_cutoff=None))
