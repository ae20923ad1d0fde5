"""Python reference controller: the oracle the generated C is checked against.

One :meth:`ReferenceController.step` per sample evaluates the symbolic kernels (CasADi's own
evaluator) exactly in the sequence the generated ``pam_ctrl_step`` runs: the reference governor
(:mod:`pamgen.model.governor`), the tracking law of :mod:`pamgen.model.controller_step` on the
governed reference, the bilinear lookup of the inverse valve table, the output.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pamgen.model import signals as sg
from pamgen.model.controller_step import ControllerKernels, build_kernels
from pamgen.model.governor import build_governor
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.valve_inverse import ValveTable


@dataclass(frozen=True)
class StepResult:
    """Outcome of one controller sample.

    Attributes
    ----------
    voltage_V : float
        Valve set-point voltage, V.
    state : numpy.ndarray
        New controller state (:data:`pamgen.model.signals.CONTROLLER_STATE` layout).
    diag : numpy.ndarray
        Diagnostics (:data:`pamgen.model.signals.DIAG` layout).
    status : int
        Status bits (:data:`pamgen.model.signals.STATUS_BITS`).
    governed_ref : numpy.ndarray or None
        The reference the tracking law followed (REF layout): the caller's, or the
        governor's while REF_LIMITED is set (None where the step does not report it).
    """

    voltage_V: float
    state: np.ndarray
    diag: np.ndarray
    status: int
    governed_ref: np.ndarray | None = None

    def diagnostic(self, name: str) -> float:
        """Value of the diagnostic signal ``name``."""
        return float(self.diag[sg.index(sg.DIAG, name)])


def table_lookup(tab: ValveTable, coords: np.ndarray) -> float:
    """Bilinear interpolation of the inverse valve table at (row, frac, col, frac).

    Parameters
    ----------
    tab : ValveTable
        The table.
    coords : numpy.ndarray
        ``[row index, row fraction, column index, column fraction]`` from ``ctrl_update``.

    Returns
    -------
    float
        Interpolated effective voltage beyond the dead zone, V.
    """
    i, fi, j, fj = int(coords[0]), float(coords[1]), int(coords[2]), float(coords[3])
    t = tab.voltage_V
    top = t[i, j] + fj * (t[i, j + 1] - t[i, j])
    bot = t[i + 1, j] + fj * (t[i + 1, j + 1] - t[i + 1, j])
    return float(top + fi * (bot - top))


def random_table_coords(tab: ValveTable, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` random valid coordinates of the inverse valve table (the checks' inputs).

    Parameters
    ----------
    tab : ValveTable
        The table.
    rng : numpy.random.Generator
        Random generator (row indices, row fractions, column indices, column fractions are
        drawn in that order).
    n : int
        Number of points.

    Returns
    -------
    numpy.ndarray
        ``(n, 4)``: ``[row index, row fraction, column index, column fraction]`` as floats.
    """
    rows, cols = tab.shape
    return np.column_stack(
        [
            rng.integers(0, rows - 1, n),
            rng.uniform(0, 1, n),
            rng.integers(0, cols - 1, n),
            rng.uniform(0, 1, n),
        ]
    ).astype(float)


class ReferenceController:
    """Reference implementation of the fixed-rate cascaded controller.

    Parameters
    ----------
    params : RigParams
        Parameter set; gains are derived from it unless ``gains`` is given.
    gains : numpy.ndarray, optional
        Override of the gain vector (:data:`pamgen.model.gains.GAIN_FIELDS` layout).
    kernels : ControllerKernels, optional
        Prebuilt kernels (saves the build time when several controllers share a rig).
    """

    def __init__(
        self,
        params: RigParams,
        gains: np.ndarray | None = None,
        kernels: ControllerKernels | None = None,
    ) -> None:
        self.params = params
        self.kernels = kernels or build_kernels(params)
        self.governor = build_governor(params)
        self.prm = np.asarray(flatten(params), float)
        self.gains = (
            np.asarray(self.kernels.gains(self.prm), float).ravel()
            if gains is None
            else np.asarray(gains, float)
        )

    def init_state(self, meas: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """Controller state for the first sample.

        Parameters
        ----------
        meas : array_like
            ``[z (m), p (Pa)]`` of the first sample.
        ref : array_like
            ``[z_d, zdot_d, zddot_d, zdddot_d]`` of the first sample.

        Returns
        -------
        numpy.ndarray
            State in the :data:`pamgen.model.signals.CONTROLLER_STATE` layout.
        """
        law = self.kernels.init(self.prm, self.gains, meas, ref)
        gov = self.governor.init(self.prm, self.gains, meas, ref)
        return np.concatenate([np.asarray(x, float).ravel() for x in (law, gov)])

    def step(self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray) -> StepResult:
        """Run one sample.

        Parameters
        ----------
        state : numpy.ndarray
            Controller state from the previous sample (or :meth:`init_state`),
            :data:`pamgen.model.signals.CONTROLLER_STATE` layout.
        meas : array_like
            ``[z (m), p (Pa)]``: encoder position and absolute muscle pressure.
        ref : array_like
            ``[z_d (m), zdot_d (m/s), zddot_d (m/s^2), zdddot_d (m/s^3)]``.

        Returns
        -------
        StepResult
            Voltage, new state, diagnostics and status.
        """
        state = np.asarray(state, float)
        meas = np.asarray(meas, float)
        n = len(sg.STATE)
        ref_gov, gst, gov_status = self.governor.step(
            self.prm, self.gains, state[n:], meas, np.asarray(ref, float)
        )
        coords, st, diag, status, direct, u_direct = self.kernels.update(
            self.prm, self.gains, state[:n], meas, ref_gov
        )
        coords = np.asarray(coords, float).ravel()
        u_tab = table_lookup(self.kernels.table, coords)
        u, stat = self.kernels.output(
            self.prm,
            u_tab,
            float(int(float(status)) | int(float(gov_status))),
            float(direct),
            float(u_direct),
        )
        return StepResult(
            float(u),
            np.concatenate([np.asarray(st, float).ravel(), np.asarray(gst, float).ravel()]),
            np.asarray(diag, float).ravel(),
            int(round(float(stat))),
            np.asarray(ref_gov, float).ravel(),
        )
