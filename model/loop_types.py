"""The types of the loop analysis: settings, the linearised loop at one point, its error.

:class:`LinearLoop` holds the plant and controller matrices of one operating point
(:class:`pamgen.model.loop_linear.Linearizer` computes them) and builds the loop transfer broken
at the valve command and the closed loop from them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pamgen.model import signals as sg

#: status bits that mean the operating point is not in the linear region
NONLINEAR_BITS = (
    sg.FAULT_MASK
    | sg.status_bit("RANGE_RETURN")
    | sg.status_bit("PRESSURE_LIMITED")
    | sg.status_bit("VALVE_SATURATED")
    | sg.status_bit("Z_IMPLAUSIBLE")
    | sg.status_bit("P_IMPLAUSIBLE")
    | sg.status_bit("STATE_RESET")
)


#: at rest: force offset that moves the desired flow off exactly zero (see operating_point), N
REST_FORCE_OFFSET_N = 1.0e-9


class AnalysisError(ValueError):
    """An operating point outside the controller's linear region or the rig's range."""


@dataclass(frozen=True)
class LoopSettings:
    """What the linearised loop includes.

    Attributes
    ----------
    spool_tau_s : float
        Time constant of the valve-spool lag, s.
    delay_samples : int
        Samples of computation delay between the controller and the valve (0 or 1).
    substeps : int
        RK4 steps per sample of the plant's discretisation.
    """

    spool_tau_s: float = 3.0e-3
    delay_samples: int = 1
    substeps: int = 10


@dataclass(frozen=True)
class LinearLoop:
    """The loop at one operating point, broken at the valve command.

    Attributes
    ----------
    z_m, zdot_m_per_s : float
        The operating point.
    Ap, Bp, Cp : numpy.ndarray
        Plant over one sample: x+ = Ap x + Bp u, y = Cp x (x = [p, z, zdot, u_spool],
        y = [z, p], u = the valve command).
    Ac, Bc, Cc, Dc : numpy.ndarray
        Controller: s+ = Ac s + Bc y, u = Cc s + Dc y (s = the controller state, STATE layout
        without ``hys_dir``, which only the reference drives).
    sample_period_s : float
        Ts, s.
    delay_samples : int
        Computation delay, samples.
    valve_V : float
        The valve command at the operating point, V.
    at_rest : bool
        True: the valve is the secant of its bridge (see module docstring).
    inverse_valve_gain : float
        Slope of the composition valve(crossing(inverse(mdot))) at the operating point (1:
        the controller inverts the valve exactly there, beyond the dead zone's crossing band;
        1.25 on the crossing's catch-up; its local error scales the inner loop's gain).
    """

    z_m: float
    zdot_m_per_s: float
    Ap: np.ndarray
    Bp: np.ndarray
    Cp: np.ndarray
    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    sample_period_s: float
    delay_samples: int
    valve_V: float
    at_rest: bool
    inverse_valve_gain: float

    def open_loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """State space (A, B, C, D) of the loop transfer L = -(delay · controller · plant).

        From the valve command injected at the break to the command returned by the
        controller (negative feedback convention: the closed loop is 1 + L = 0).
        """
        nP, nC = self.Ap.shape[0], self.Ac.shape[0]
        A = np.block([[self.Ap, np.zeros((nP, nC))], [self.Bc @ self.Cp, self.Ac]])
        B = np.vstack([self.Bp, np.zeros((nC, 1))])
        C = np.hstack([self.Dc @ self.Cp, self.Cc])
        D = np.zeros((1, 1))
        for _ in range(self.delay_samples):  # u_applied[k] = u_computed[k-1]
            n = A.shape[0]
            A = np.block([[A, np.zeros((n, 1))], [C, np.zeros((1, 1))]])
            B = np.vstack([B, D])
            C = np.hstack([np.zeros((1, n)), np.ones((1, 1))])
            D = np.zeros((1, 1))
        return A, B, -C, -D

    def closed_loop_matrix(self) -> np.ndarray:
        """State matrix of the closed loop (the break reconnected)."""
        A, B, C, D = self.open_loop()
        return A - B @ C / (1.0 + D[0, 0])

    def measurement_noise_loop(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The closed loop driven by noise on the measurements: (A, Bw, Cu, Du).

        x+ = A x + Bw w, u = Cu x + Du w, with w = [position, pressure] reading errors added
        to y = Cp x_plant and u the valve command the controller computes (before the
        computation delay).  The states are those of :meth:`open_loop` (plant, controller,
        delay); A equals :meth:`closed_loop_matrix`.
        """
        nP, nC, d = self.Ap.shape[0], self.Ac.shape[0], self.delay_samples
        n = nP + nC + d
        ny = self.Cp.shape[0]
        Cu = np.hstack([self.Dc @ self.Cp, self.Cc, np.zeros((1, d))])
        Du = self.Dc.copy()
        A = np.zeros((n, n))
        Bw = np.zeros((n, ny))
        A[nP : nP + nC, :nP] = self.Bc @ self.Cp
        A[nP : nP + nC, nP : nP + nC] = self.Ac
        Bw[nP : nP + nC] = self.Bc
        A[:nP, :nP] = self.Ap
        if d == 0:  # the command reaches the plant in the same sample
            A[:nP] += self.Bp @ Cu
            Bw[:nP] = self.Bp @ Du
        else:  # a shift register: the plant sees the command of d samples ago
            A[:nP, n - 1 : n] = self.Bp
            A[nP + nC, :] = Cu
            Bw[nP + nC] = Du
            for i in range(1, d):
                A[nP + nC + i, nP + nC + i - 1] = 1.0
        return A, Bw, Cu, Du
