"""The pictures of `tune` and `simulate`, like the paper's figures, as PNG bytes.

matplotlib's object API with the Agg canvas: no display, no pyplot state, nothing global.
"""

from __future__ import annotations

import io

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from codegen.design.l_search import LSearch

SIZE = (8.0, 4.0)  # inches
DPI = 110


def _png(figure: Figure) -> bytes:
    FigureCanvasAgg(figure)
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=DPI, metadata={"Software": None})
    return buffer.getvalue()


def cost_curve_png(found: LSearch) -> bytes:
    """The cost over L on a log axis with the optimiser's L marked (the paper's Figs. 2, 4)."""
    figure = Figure(figsize=SIZE, layout="constrained")
    axes = figure.add_subplot()
    derivative = "x'" if found.estimator == "sta" else "x''"
    axes.loglog(found.grid, found.cost, "o-", markersize=3, label="grid")
    axes.loglog([found.L], [found.best_cost], "r*", markersize=12,
                  label=f"bounded search: L = {found.L:.4g}")
    axes.set_xlabel("L")
    axes.set_ylabel(f"mean of ({derivative} - estimate)^2")
    axes.set_title(f"{found.estimator.upper()}: derivative error against L")
    axes.grid(True, which="both", alpha=0.3)
    axes.legend()
    return _png(figure)


#: The zoom panel shows this long a stretch around the steepest change of the reference.
ZOOM_SECONDS = 1.0


def zoom_window(t: np.ndarray, trace: np.ndarray) -> tuple[float, float]:
    """ZOOM_SECONDS of t centred on the largest step of `trace` (the whole record if
    shorter), so that the zoom shows the edge where estimates differ most."""
    if t[-1] - t[0] <= ZOOM_SECONDS or len(trace) < 2:
        return float(t[0]), float(t[-1])
    centre = float(t[int(np.argmax(np.abs(np.diff(trace))))])
    start = min(max(centre - ZOOM_SECONDS / 2, float(t[0])), float(t[-1]) - ZOOM_SECONDS)
    return start, start + ZOOM_SECONDS


def traces_png(t: np.ndarray, reference: np.ndarray | None, reference_label: str,
               estimates: dict[str, np.ndarray], ylabel: str, title: str) -> bytes:
    """Estimates of several targets over a reference trace (the paper's Figs. 3, 5, 8, 9):
    the whole record above, a ZOOM_SECONDS stretch around the reference's steepest change
    below (marked in the upper panel), one legend outside the data."""
    figure = Figure(figsize=(SIZE[0] + 2.0, SIZE[1] * 1.6), layout="constrained")
    whole, zoom = figure.subplots(2, 1)
    start, end = zoom_window(t, reference if reference is not None
                             else next(iter(estimates.values())))
    inside = (t >= start) & (t <= end)
    for axes, keep in ((whole, slice(None)), (zoom, inside)):
        if reference is not None:
            axes.plot(t[keep], reference[keep], color="black", linewidth=1.2,
                      label=reference_label)
        for label, values in estimates.items():
            axes.plot(t[keep], values[keep], linewidth=0.8, alpha=0.85, label=label)
        axes.set_xlabel("t, s")
        axes.set_ylabel(ylabel)
        axes.grid(True, alpha=0.3)
    whole.axvspan(start, end, color="grey", alpha=0.15)
    whole.set_title(title)
    zoom.set_title(f"zoom: {start:.3g} s to {end:.3g} s (shaded above)")
    handles, labels = whole.get_legend_handles_labels()
    figure.legend(handles, labels, loc="outside right upper")
    return _png(figure)
