"""PNG figures: a run's, like the paper's (Sec. V), and a campaign's outcomes and success
maps. matplotlib (the ``plot`` extra) is imported by :mod:`sitl.plots.figures` alone.
"""

from sitl.plots.campaign import OUTCOMES, campaign_figures, plot_campaign, plot_command, read_results
from sitl.plots.figures import PlotError
from sitl.plots.run import FIGURES

__all__ = [
    "FIGURES",
    "OUTCOMES",
    "PlotError",
    "campaign_figures",
    "plot_campaign",
    "plot_command",
    "read_results",
]
