"""Python reference controller: the oracle the generated C is checked against.

One :meth:`ReferenceController.step` per sample evaluates the symbolic kernels (CasADi's own
evaluator) exactly in the sequence the generated ``pam_ctrl_step`` runs: the reference governor
(:mod:`pamgen.model.governor`), the tracking law of :mod:`pamgen.model.controller_step` on the
governed reference, the output.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from pamgen.model import signals as sg
from pamgen.model.controller_kernels import ControllerKernels, build_kernels
from pamgen.model.governor_kernels import build_governor
from pamgen.model.logic import FINITE_LIMIT
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.supervision import NOT_STARTED, TRACKING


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

    def init_state(self, meas: np.ndarray, ref: np.ndarray, braked: bool = False) -> np.ndarray:
        """Controller state for the first sample (``pam_ctrl_init``; the status is dropped).

        Parameters
        ----------
        meas : array_like
            ``[z (m), p (Pa)]`` of the first sample.
        ref : array_like
            ``[z_d, zdot_d, zddot_d, zdddot_d]`` of the first sample.
        braked : bool
            A brake holds the load (the hold band is not checked).

        Returns
        -------
        numpy.ndarray
            State in the :data:`pamgen.model.signals.CONTROLLER_STATE` layout (a refused start:
            the not-started state, see :meth:`start`).
        """
        return self.start(meas, ref, braked)[0]

    def start(
        self, meas: np.ndarray, ref: np.ndarray, braked: bool = False
    ) -> tuple[np.ndarray, int]:
        """``pam_ctrl_init``: the state and the start-up bits (0: started).

        Parameters
        ----------
        meas, ref : array_like
            Measurement and reference of the first sample.
        braked : bool
            A brake holds the load.

        Returns
        -------
        state : numpy.ndarray
            CONTROLLER_STATE layout: the law's, then the governor's
            (``ref_governor_init``).
        status : int
            :data:`pamgen.model.signals.START_BITS` that refused (0: started).
        """
        meas, ref = np.asarray(meas, float), np.asarray(ref, float)
        st, status = self.kernels.init(self.prm, self.gains, meas, ref, float(braked))
        return self._with_governor(st, meas, ref), int(round(float(status)))

    def _with_governor(self, law: Any, meas: np.ndarray, ref: np.ndarray) -> np.ndarray:
        """The law's state followed by the governor's, started from ``meas`` and ``ref``."""
        gov = self.governor.init(self.prm, self.gains, meas, ref)
        return np.concatenate([np.asarray(x, float).ravel() for x in (law, gov)])

    def ack(
        self, state: np.ndarray, meas: np.ndarray, ref: np.ndarray, braked: bool = False
    ) -> tuple[np.ndarray, int]:
        """``pam_ctrl_ack``: acknowledge a latched fault.

        Parameters
        ----------
        state : numpy.ndarray
            The current state.
        meas, ref : array_like
            Measurement and reference of this sample.
        braked : bool
            A brake holds the load.

        Returns
        -------
        state : numpy.ndarray
            The state after the call (the law's unchanged when refused; the governor's
            started from this sample either way, as ``pam_ctrl_ack``).
        status : int
            0 (acknowledged, or nothing to acknowledge) or the start-up bits that refused.
        """
        meas, ref = np.asarray(meas, float), np.asarray(ref, float)
        n = len(sg.STATE)
        st, status = self.kernels.ack(
            self.prm, self.gains, np.asarray(state, float)[:n], meas, ref, float(braked)
        )
        return self._with_governor(st, meas, ref), int(round(float(status)))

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
        if state[sg.index(sg.STATE, "sup_mode")] == NOT_STARTED:
            # pam_ctrl_step (codegen/runtime/controller_runtime.c): a refused start holds at the
            # safe voltage with the brake requested, the state kept, the kernel not called
            bits = sg.status_bit("SAFE_STOP") | sg.status_bit("BRAKE_REQUEST")
            if state[sg.index(sg.STATE, "p_fault")] != 0.0:
                bits |= sg.status_bit("P_FAULT")
            if state[sg.index(sg.STATE, "z_fault")] != 0.0:
                bits |= sg.status_bit("Z_FAULT")
            kept = state.copy()
            kept[sg.index(sg.STATE, "u_cmd_V")] = self.params.valve.safe_voltage_V
            return StepResult(
                float(self.params.valve.safe_voltage_V), kept, np.zeros(len(sg.DIAG)), bits
            )
        # (a copy of the caller's sample: the governed reference may be it, returned)
        meas, r = np.asarray(meas, float), np.array(ref, float)
        n = len(sg.STATE)
        if state[sg.index(sg.STATE, "sup_mode")] != TRACKING:
            # a safe stop or hold runs (the law ignores the caller's reference): the governor
            # rests at the stop's reference (its init checks it), that rest is the governed
            # reference, and its step is not run; tracking joins the caller's from there
            rest = np.array([state[sg.index(sg.STATE, "z_ref_prev_m")], 0.0, 0.0, 0.0])
            gst = np.asarray(self.governor.init(self.prm, self.gains, meas, rest), float).ravel()
            ref_gov, gov_status = np.array([gst[0], gst[1], gst[2], 0.0]), 0.0
            if not np.all(np.abs(r) <= FINITE_LIMIT):
                ref_gov = r  # a non-finite sample is passed on, as the governor passes it
        elif float(self.governor.idle(self.prm, self.gains, state[n:], r)):
            # the governor idle: it passes the sample and keeps its state (GovernorKernels.idle:
            # its step's outputs as numbers)
            ref_gov, gst, gov_status = r, state[n:], 0.0
        elif float(self.governor.rest(self.prm, self.gains, state[n:], r)):
            # the sample at rest where the governed sample rests: the governor's outputs there
            # (GovernorKernels.at_rest: the same values as its step's)
            ref_gov, gst, gov_status = self.governor.at_rest(self.prm, state[n:], r)
        else:
            ref_gov, gst, gov_status = self.governor.step(self.prm, self.gains, state[n:], meas, r)
        e_V, st, diag, status, direct, u_direct = self.kernels.update(
            self.prm, self.gains, state[:n], meas, ref_gov
        )
        u, stat = self.kernels.output(
            self.prm,
            float(e_V),
            float(_combined_status(int(float(status)), int(float(gov_status)))),
            float(direct),
            float(u_direct),
        )
        st = np.asarray(st, float).ravel().copy()
        # pam_ctrl_step stores the set-point voltage for the next sample's pressure prediction
        st[sg.index(sg.STATE, "u_cmd_V")] = float(u)
        return StepResult(
            float(u),
            np.concatenate([st, np.asarray(gst, float).ravel()]),
            np.asarray(diag, float).ravel(),
            int(round(float(stat))),
            np.asarray(ref_gov, float).ravel(),
        )


def _combined_status(law: int, governor: int) -> int:
    """The law's and the governor's bits or-ed (both may report STATE_RESET).

    REF_LIMITED only while the law tracks: during SAFE_STOP the reference is ignored, and
    nothing is governed (``pam_ctrl_step``).
    """
    bits = law | governor
    if bits & sg.status_bit("SAFE_STOP"):
        bits &= ~sg.status_bit("REF_LIMITED")
    return bits
