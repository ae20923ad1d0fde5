"""The record of a closed-loop run: its columns and :class:`SimResult`.

The one definition of the record layout of the C harness (``sim/csim/harness.h``, checked
against :func:`harness_layout` when a library is loaded): :data:`COLUMNS` (every record),
the plant's own columns (named by the plant's binding), :data:`TAIL_COLUMNS`, then
:data:`STATE_COLUMNS`; :func:`record_columns` gives a record's names.  A light module (numpy
and the signal names only), so that the independent plant's workers (:mod:`pamgen.sim.robustness`)
do not import CasADi or SymPy; :mod:`pamgen.sim.simulate` re-exports :data:`COLUMNS` and
:class:`SimResult`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pamgen.model import signals as sg

#: signals of every record, in order (then the controller's diagnostics: :data:`COLUMNS`)
SIGNALS = (
    "t_s",
    "z_m",
    "zdot_m_per_s",
    "p_Pa",
    "u_spool_V",
    "z_meas_m",
    "p_meas_Pa",
    "z_ref_m",
    "zdot_ref_m_per_s",
    "zddot_ref_m_per_s2",
    "zdddot_ref_m_per_s3",
    "valve_V",
    "status",
)
#: every record's columns: the signals and the diagnostics
COLUMNS = SIGNALS + tuple(d.name for d in sg.DIAG)
#: after the plant's own columns: the command the plant received, its right-hand-side count
TAIL_COLUMNS = ("valve_applied_V", "rhs_evaluations")
#: last block: the controller state after the step
STATE_COLUMNS = tuple(f"state_{s.name}" for s in sg.CONTROLLER_STATE)
#: record widths: the signals only, with the plant's and the tail columns, with the state
WIDTHS = ("signals", "plant", "state")


def record_columns(own: tuple[str, ...], width: str) -> tuple[str, ...]:
    """Column names of a harness record.

    Parameters
    ----------
    own : tuple of str
        The plant's own columns.
    width : {"signals", "plant", "state"}
        Where the row ends: after :data:`COLUMNS`, after :data:`TAIL_COLUMNS` or after
        :data:`STATE_COLUMNS`.

    Returns
    -------
    tuple of str
        The names, in the row's order.
    """
    blocks = (COLUMNS, own + TAIL_COLUMNS, STATE_COLUMNS)
    return sum(blocks[: WIDTHS.index(width) + 1], ())


def harness_layout() -> str:
    """The layout as ``pam_hn_columns()`` of ``sim/csim/harness.c`` spells it."""
    return ",".join(
        [
            *SIGNALS,
            f"diag[{len(sg.DIAG)}]",
            "own",
            *TAIL_COLUMNS,
            f"state[{len(sg.CONTROLLER_STATE)}]",
        ]
    )


@dataclass(frozen=True)
class SimResult:
    """Recorded signals of one closed-loop run (one row per control sample).

    Attributes
    ----------
    data : numpy.ndarray
        (n_steps, len(columns)).
    wall_time_s : float
        Wall time of the simulation loop alone, s.
    columns : tuple of str
        Column names: :data:`COLUMNS`, for the independent plant followed by its own.
    plant_status : int
        0, or the independent plant's error (left its physical domain: the run stops there
        and ``data`` holds the samples up to it).
    integrator : dict
        Counters of the consistent truth's adaptive integration in the C loop (``steps``,
        ``rejected``, ``rhs`` evaluations); empty otherwise.
    """

    data: np.ndarray
    wall_time_s: float
    columns: tuple[str, ...] = COLUMNS
    plant_status: int = 0
    integrator: dict[str, float] = field(default_factory=dict)

    def col(self, name: str) -> np.ndarray:
        """One signal by its column name."""
        return self.data[:, self.columns.index(name)]
