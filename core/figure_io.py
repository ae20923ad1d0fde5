"""Bare Matplotlib figures with fixed margins, and their PNG output (no pyplot).

The report and analysis figures of ``pamgen identify --report``, ``pamgen analyze`` and
``pamgen reidentify`` are drawn on a :class:`matplotlib.figure.Figure` with an Agg canvas:
pyplot's backend selection and figure registry cost import time, and its figures need
closing.  Their margins are fixed, in inches: a constrained layout measures every text (tick
labels included) three times before it draws, about half of a figure's cost.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

#: resolution of every figure written here, dots per inch
DPI = 150
#: zlib level of the PNGs: level 3 costs about 60 % of the default 6 for files ~10 % larger
PNG_COMPRESS_LEVEL = 3


def bare_figure(
    width_in: float,
    height_in: float,
    *,
    left: float,
    right: float,
    top: float,
    bottom: float,
    hspace: float | None = None,
    wspace: float | None = None,
) -> Any:
    """A Figure on an Agg canvas with the given margins, inches from each edge.

    Parameters
    ----------
    width_in, height_in : float
        Figure size, inches.
    left, right, top, bottom : float
        Room for the labels at each edge, inches.
    hspace, wspace : float, optional
        Space between panels as a fraction of a panel's height (width).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (``fig.subplots`` adds the panels).
    """
    # deferred: importing it at the top would load NumPy, Matplotlib with this module
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    # deferred: importing it at the top would load NumPy, Matplotlib with this module
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(fig)  # attaches itself: draw() and savefig() without pyplot
    fig.subplots_adjust(
        left=left / width_in,
        right=1.0 - right / width_in,
        top=1.0 - top / height_in,
        bottom=bottom / height_in,
        hspace=hspace,
        wspace=wspace,
    )
    return fig


def save_png(fig: Any, path: Path, dpi: float = DPI) -> None:
    """Write ``fig`` as a PNG of ``dpi`` dots per inch (zlib level :data:`PNG_COMPRESS_LEVEL`).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : Path
        The PNG to write.
    dpi : float
        Resolution, dots per inch.
    """
    fig.savefig(path, dpi=dpi, pil_kwargs={"compress_level": PNG_COMPRESS_LEVEL})
