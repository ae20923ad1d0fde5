"""Identification of the rig's physical parameters from measurement files (issue 5).

One module per experiment of the paper's section 3: :mod:`~model.identify.area` (eq. 12-14),
:mod:`~model.identify.volume` (eq. 7), :mod:`~model.identify.valve` (eq. 4-6, closed vessel),
:mod:`~model.identify.friction` (eq. 9); :mod:`~model.identify.pipeline` runs them on a data
directory and assembles a complete, validated parameter set.  Issue 16: the ramps' force
balance with sensor offset and hysteresis (:mod:`~model.identify.effects`,
:mod:`~model.identify.area_effects`), the valve's flow shape (:mod:`~model.identify.valve_shape`),
the adequacy checks (:mod:`~model.identify.adequacy`, :mod:`~model.identify.checks`) and the
held-out validation (:mod:`~model.identify.holdout`).  File format and experiments:
``docs/identification.md``.
"""

from typing import Any

from pamgen.identify.io import IdentificationError, IdentificationWarning

_PIPELINE = ("EXPERIMENTS", "Identification", "identify_dir")


def __getattr__(name: str) -> Any:
    """The pipeline (SciPy) is imported on first use, not with the package."""
    if name in _PIPELINE:
        # deferred: importing it at the top would load SciPy, CasADi with this module
        from pamgen.identify import pipeline

        return getattr(pipeline, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "EXPERIMENTS",
    "IdentificationError",
    "IdentificationWarning",
    "Identification",
    "identify_dir",
]
