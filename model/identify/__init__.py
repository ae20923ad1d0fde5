"""Identification of the rig's physical parameters from measurement files (issue 5).

One module per experiment of the paper's section 3: :mod:`~model.identify.area` (eq. 12-14),
:mod:`~model.identify.volume` (eq. 7), :mod:`~model.identify.valve` (eq. 4-6, closed vessel),
:mod:`~model.identify.friction` (eq. 9); :mod:`~model.identify.pipeline` runs them on a data
directory and assembles a complete, validated parameter set.  File format and experiments:
``docs/identification.md``.
"""

from typing import Any

from pamgen.model.identify.io import IdentificationError, IdentificationWarning

_PIPELINE = ("EXPERIMENTS", "Identification", "identify_dir")


def __getattr__(name: str) -> Any:
    """The pipeline (SciPy) is imported on first use, not with the package."""
    if name in _PIPELINE:
        from pamgen.model.identify import pipeline

        return getattr(pipeline, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "EXPERIMENTS",
    "IdentificationError",
    "IdentificationWarning",
    "Identification",
    "identify_dir",
]
