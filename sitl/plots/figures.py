"""matplotlib, the one module of the project that imports it (the ``plot`` extra), with
the Agg backend so no display is needed; and the error every figure reports."""

from __future__ import annotations

from typing import Any

plt: Any
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # told when a figure is asked for
    plt = None

PLOT_MISSING = "matplotlib is not installed; install the plot extra: pip install 'formation[plot]'"


class PlotError(RuntimeError):
    """A folder that cannot be plotted (missing files, no matplotlib)."""


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend; PlotError without matplotlib."""
    if plt is None:
        raise PlotError(PLOT_MISSING)
    return plt
