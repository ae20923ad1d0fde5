"""Linearisation of the sampled closed loop at an operating point (``pamgen analyze``).

The loop is linearised from the same CasADi graphs the C is printed from:

* the controller: ``ctrl_update`` (its effective voltage, the exact inverse of the valve's
  flow) -> ``ctrl_output`` (:func:`pamgen.model.controller_kernels.build_kernels`), a
  discrete-time system from the measurements ``[z, p]`` to the valve command;
* the plant: the model-consistent truth, eq. (15) with the 3 ms valve-spool lag
  (:mod:`pamgen.model.truth.symbolic`), integrated over one sample with the command held
  (zero-order hold: the sample-and-hold of the fixed-rate loop) by the RK4 substeps of the
  simulation;
* optionally one sample of computation delay between the controller and the valve.

An operating point is a steady motion at position z and velocity v (v = 0: at rest): the
reference moves at v, the force balances the weight and the friction, the estimators are at
their steady values, and the pressure follows the changing piston area (eq. 19 with p_d = p).
The Jacobians are taken at that instant (frozen coefficients: the motion changes A(z) and
V(z) slowly compared with the loop's dynamics).

Dead zone: moving, the valve passes the flow the motion needs, beyond the dead zone and its
crossing band, where the inverse and the crossing invert the valve exactly (the composition
inverse∘crossing∘valve has slope 1; g = 1.25 on the catch-up, :mod:`pamgen.model.valve_inverse`).
At rest the flow is zero, inside the dead zone, whose local slope is 0; there the valve is
replaced by the secant over the crossing band, (phi(U_hi) - phi(U_lo)) / (U_hi - U_lo), and the
crossing by its own secant (U_hi - U_lo) / (2 b) (composition slope ~1);
:func:`bridge_describing_function` gives the gain an oscillation of a given amplitude actually
sees (docs/analysis.md).
"""

from __future__ import annotations

from functools import cached_property
from typing import Any

import casadi as ca
import numpy as np

from pamgen.model import signals as sg
from pamgen.model.controller_kernels import ControllerKernels, build_kernels
from pamgen.model.controller_state import measured_force
from pamgen.model.friction import friction_force
from pamgen.model.gains import split_gains
from pamgen.model.loop_types import (  # noqa: F401  (re-exported: the analysis' public types)
    NONLINEAR_BITS,
    REST_FORCE_OFFSET_N,
    AnalysisError,
    LinearLoop,
    LoopSettings,
)
from pamgen.model.muscle import piston_area
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.plant import pressure_rate, trolley_acceleration
from pamgen.model.symbols import numeric_view
from pamgen.model.valve_flow import valve_mass_flow


def _plant_rhs(x: Any, u: Any, prm: Any, mass: Any, tau: Any, valve: Any) -> Any:
    """Eq. (15) with the spool lag, with the valve model ``valve(p, u_spool)`` a parameter.

    As :func:`pamgen.model.truth.symbolic.truth_rhs_expr` (the secant at rest); with the
    valve of eq. (6) it is the truth's right-hand side (``tests/sim/test_analysis.py``).
    """
    p, z, zdot, u_s = x[0], x[1], x[2], x[3]
    v = prm.valve
    u_sat = ca.fmin(ca.fmax(u, v.voltage_min_V), v.voltage_max_V)
    return ca.vertcat(
        pressure_rate(p, z, zdot, valve(p, u_s), prm),
        zdot,
        trolley_acceleration(p, z, zdot, prm, mass),
        (u_sat - u_s) / tau,
    )


def bridge_voltages(params: RigParams) -> tuple[float, float]:
    """Ends of the dead-zone crossing, (U_lo, U_hi): the voltages of effective voltage -+b, V.

    Beyond them the inverse is exact (:func:`pamgen.model.valve_inverse.crossing_voltage`).
    """
    v = params.valve
    w = v.deadzone_halfwidth_V + v.blend_width_V
    return v.zero_shift_V - w, v.zero_shift_V + w


#: the cached CasADi functions of a :class:`Linearizer` that do not depend on the poles
_SHARED = (
    "_controller_jacobian",
    "_plant_jacobians",
    "_plant_steps",
    "_valve_function",
    "_valve_slope_function",
)


class Linearizer:
    """Linearises the loop of one parameter set at operating points.

    Parameters
    ----------
    params : RigParams
        The rig (controller and plant: the loop as designed on its own model).
    settings : LoopSettings, optional
        Spool lag, computation delay, plant substeps.
    kernels : ControllerKernels, optional
        Prebuilt controller kernels of ``params``.
    """

    def __init__(
        self,
        params: RigParams,
        settings: LoopSettings | None = None,
        kernels: ControllerKernels | None = None,
    ) -> None:
        self.params = params
        self.settings = settings or LoopSettings()
        self.kernels = kernels or build_kernels(params)
        self.prm = np.asarray(flatten(params), float)
        self.gains = np.asarray(self.kernels.gains(self.prm), float).ravel()
        self.view = numeric_view(params)
        self.Ts = params.controller.sample_period_s

    def retuned(self, params: RigParams) -> Linearizer:
        """A linearizer of ``params``, which differ from this one's in the controller's poles only.

        The CasADi Jacobians (the controller's take the parameters and gains as inputs, the
        plant's depend on the rig alone) are shared: ``pamgen tune`` linearises many pole sets
        of one rig.

        Raises
        ------
        ValueError
            When ``params`` differ in anything but the poles.
        """
        poles = {
            "controller__tracking_poles_per_s": params.controller.tracking_poles_per_s,
            "controller__observer_poles_per_s": params.controller.observer_poles_per_s,
            "controller__velocity_observer_pole_per_s": (
                params.controller.velocity_observer_pole_per_s
            ),
        }
        if self.params.replace(**poles) != params:
            raise ValueError("retuned: the parameters differ in more than the poles")
        out = Linearizer(params, self.settings, self.kernels)
        for name in _SHARED:
            out.__dict__[name] = getattr(self, name)  # built here once, then shared
        return out

    @cached_property
    def _controller_jacobian(self) -> ca.Function:
        """``(prm, gains, st, y, r) -> (e, st+, u, Jacobians, status)``.

        The Jacobians: of ``st+``, of the effective voltage ``e`` and of the desired flow
        (the update's ``mass_flow_des_kg_per_s``) in ``(st, y)``, of ``u`` in ``e`` and in
        ``(st, y)`` (its direct part, with ``e`` held).
        """
        prm = ca.SX.sym("prm", self.prm.size)
        gains = ca.SX.sym("gains", self.gains.size)
        st = ca.SX.sym("st", len(sg.STATE))
        y = ca.SX.sym("y", len(sg.MEAS))
        r = ca.SX.sym("r", len(sg.REF))
        e, st_n, diag, status, direct, u_direct = self.kernels.update(prm, gains, st, y, r)
        mdot = diag[sg.index(sg.DIAG, "mass_flow_des_kg_per_s")]
        e_held = ca.SX.sym("e")
        u_held, _ = self.kernels.output(prm, e_held, status, direct, u_direct)
        u = ca.substitute(u_held, e_held, e)
        sy = ca.vertcat(st, y)
        return ca.Function(
            "ctrl_jac",
            [prm, gains, st, y, r],
            [
                e,
                st_n,
                u,
                ca.jacobian(st_n, sy),
                ca.jacobian(e, sy),
                ca.jacobian(mdot, sy),
                ca.substitute(ca.jacobian(u_held, e_held), e_held, e),
                ca.substitute(ca.jacobian(u_held, sy), e_held, e),
                status,
            ],
        )

    @cached_property
    def _plant_jacobians(self) -> dict[bool, ca.Function]:
        """One RK4 substep ``jac(x, u, u0) -> (x+, dx+/dx, dx+/du)`` per valve model.

        Moving: the truth's right-hand side; at rest: the valve replaced by its bridge secant
        through the spool voltage u0.  :meth:`_plant_step_jacobian` chains the substeps.
        """
        x, u, u0 = ca.SX.sym("x", 4), ca.SX.sym("u"), ca.SX.sym("u0")
        s, m = self.settings, self.params.load.mass_kg
        lo, hi = bridge_voltages(self.params)
        view = self.view

        def secant(p: Any, us: Any) -> Any:
            slope = (valve_mass_flow(p, hi, view) - valve_mass_flow(p, lo, view)) / (hi - lo)
            return slope * (us - u0)

        def real(p: Any, us: Any) -> Any:
            return valve_mass_flow(p, us, view)

        h = self.Ts / s.substeps
        out = {}
        for rest, valve in ((True, secant), (False, real)):
            k1 = _plant_rhs(x, u, view, m, s.spool_tau_s, valve)
            k2 = _plant_rhs(x + 0.5 * h * k1, u, view, m, s.spool_tau_s, valve)
            k3 = _plant_rhs(x + 0.5 * h * k2, u, view, m, s.spool_tau_s, valve)
            k4 = _plant_rhs(x + h * k3, u, view, m, s.spool_tau_s, valve)
            xn = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            out[rest] = ca.Function(
                "plant_jac", [x, u, u0], [xn, ca.jacobian(xn, x), ca.jacobian(xn, u)]
            )
        return out

    @cached_property
    def _plant_steps(self) -> dict[tuple[bytes, float, bool], tuple[np.ndarray, np.ndarray]]:
        """:meth:`_plant_step_jacobian`'s results by their exact inputs.

        Shared when retuned: the plant is the rig's alone, and the pole sets of one rig meet
        at the same points.
        """
        return {}

    def _plant_step_jacobian(
        self, x: np.ndarray, u: float, at_rest: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians of the plant over one sample (the substeps chained), command held.

        A pure function of its inputs: kept by their exact values (read-only arrays).
        """
        xi = np.asarray(x, float)
        key = (xi.tobytes(), float(u), bool(at_rest))
        kept = self._plant_steps.get(key)
        if kept is not None:
            return kept
        f = self._plant_jacobians[at_rest]
        A, B = np.eye(4), np.zeros((4, 1))
        for _ in range(self.settings.substeps):
            xn, Ai, Bi = (np.asarray(o, float) for o in f(xi, u, u))
            A, B = Ai @ A, Ai @ B + Bi
            xi = xn.ravel()
        A.setflags(write=False)
        B.setflags(write=False)
        self._plant_steps[key] = (A, B)
        return A, B

    def operating_point(self, z: float, v: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Plant state, controller state and reference of the steady motion at (z, v).

        Returns
        -------
        x_plant : numpy.ndarray
            ``[p, z, zdot, u_spool]`` (the spool still to be set to the command).
        state : numpy.ndarray
            Controller state (STATE layout).
        ref : numpy.ndarray
            ``[z, v, 0, 0]``.
        """
        prm, c = self.view, self.params.controller
        if not c.z_min_m <= z <= c.z_max_m:
            raise AnalysisError(f"operating point z = {z} m is outside [z_min, z_max]")
        ld = self.params.load
        area = float(piston_area(z, prm))
        weight = ld.mass_kg * ld.gravity_m_per_s2
        p = self.params.gas.ambient_pressure_Pa + (weight + float(friction_force(v, prm))) / area
        g = split_gains(self.gains)
        K, V, H = g["K"], g["V"], g["H"]
        # in steady motion the hysteresis direction state has settled at the motion's sign
        h = float(np.sign(v))
        f_meas = float(measured_force(p, z, v, prm, h))
        # the force command that holds p_d = p (eq. 21), hence nu = the feed-forward rate
        f_dis = V[0] * z + V[1] * v - K[0] * f_meas - K[1] * z - K[2] * v - f_meas
        if v == 0.0:
            # at rest the desired flow is exactly 0, where the inverse switches between its
            # filling and venting slopes: a force 1e-9 N off the balance (1e-13 kg/s) keeps the
            # Jacobians off the switch (the rest linearisation takes the desired flow's slope
            # through the bridge's secant, not E's)
            f_dis += REST_FORCE_OFFSET_N
        state = np.zeros(len(sg.STATE))
        idx = {s.name: i for i, s in enumerate(sg.STATE)}
        state[idx["rho_dis_N"]] = f_dis - H[0] * v
        state[idx["rho_force_N"]] = f_meas - H[1] * v
        state[idx["zdot_hat_m_per_s"]] = v
        state[idx["z_ref_prev_m"]] = z - v * self.Ts
        state[idx["p_pred_Pa"]] = p
        state[idx["hys_dir"]] = h
        # the supervision's steady state: the previous reading one sample back, the one-step
        # allowance of the pressure residual (model.supervision), no fault
        state[idx["z_meas_prev_m"]] = z - v * self.Ts
        state[idx["p_allow_Pa"]] = prm.supervision.pressure_drift_Pa_per_s * self.Ts
        x, r = np.array([p, z, v, 0.0]), np.array([z, v, 0.0, 0.0])
        if v != 0.0:
            # the inverse is the valve model's to the fitted flow function's error: in steady
            # motion the observer's disturbance estimate makes up for what is left, so that the
            # valve passes the flow the motion needs; find that estimate (the loop's own
            # steady state)
            state[idx["rho_dis_N"]] += self._flow_offset(x, state, r)
        return x, state, r

    def reading(self, x: np.ndarray) -> np.ndarray:
        """The controller's measurement ``[z, p + offset]`` of plant state ``x``.

        The model's plant has no sensor offset of its own; the parameter file's
        ``sensors.pressure_offset_Pa`` is the rig's, so its reading carries it (a constant:
        the linearisation is the same).
        """
        return np.array([x[1], x[0] + self.params.sensors.pressure_offset_Pa])

    def _flow_offset(self, x: np.ndarray, state: np.ndarray, ref: np.ndarray) -> float:
        """Disturbance-estimate offset, N, at which the valve passes the flow the motion needs."""
        # deferred: importing it at the top would load SciPy with this module
        from scipy.optimize import brentq

        y = self.reading(x)
        i_dis = sg.index(sg.STATE, "rho_dis_N")
        need = self._desired_flow(state, y, ref)  # with p_d = p: the flow eq. (3) needs
        phi = self._valve_function

        def excess(offset: float) -> float:
            st = state.copy()
            st[i_dis] += offset
            e, _, _, status, direct, u_direct = self.kernels.update(
                self.prm, self.gains, st, y, ref
            )
            u, _ = self.kernels.output(self.prm, e, status, direct, u_direct)
            return float(phi(x[0], float(u))) - need

        span = 0.05 * self.params.load.mass_kg * self.params.load.gravity_m_per_s2
        lo, hi = -span, span
        for _ in range(8):
            if excess(lo) > 0.0 > excess(hi):
                return float(brentq(excess, lo, hi, xtol=1e-9))
            lo, hi = 2.0 * lo, 2.0 * hi
        raise AnalysisError(
            f"operating point z = {x[1]} m, v = {x[2]} m/s: no steady state in which the valve "
            "passes the flow the motion needs"
        )

    @cached_property
    def _valve_function(self) -> ca.Function:
        p, u = ca.SX.sym("p"), ca.SX.sym("u")
        return ca.Function("phi", [p, u], [valve_mass_flow(p, u, self.view)])

    def linearize(self, z: float, v: float) -> LinearLoop:
        """The loop at the steady motion (z, v), broken at the valve command.

        Raises
        ------
        AnalysisError
            When the point is outside the range or a limit of the controller is active there
            (pressure limits, valve saturation, faults: the loop is not linear).
        """
        x, st, ref = self.operating_point(z, v)
        y = self.reading(x)
        out = self._controller_jacobian(self.prm, self.gains, st, y, ref)
        e_a, _, u0_a, J_st, J_e, J_mdot, du_de_a, J_u, status_a = (
            np.asarray(o, float) for o in out
        )
        e0, u0, du_de, status = (a.item() for a in (e_a, u0_a, du_de_a, status_a))
        bits = int(round(status)) | (sg.status_bit("VALVE_SATURATED") if du_de == 0.0 else 0)
        if bits & NONLINEAR_BITS:
            raise AnalysisError(
                f"operating point z = {z} m, v = {v} m/s: the controller is not in its linear "
                f"region there (status {bits})"
            )
        ns = len(sg.STATE)
        at_rest = v == 0.0
        p_used, mdot = float(x[0]), self._desired_flow(st, y, ref)
        phi_u, _ = self._valve_slopes(p_used, u0, at_rest)
        if at_rest:
            # across the crossing band, whose secant inverse∘crossing∘valve is 1 for an
            # oscillation spanning it (the inverse and the crossing invert each flow direction
            # exactly beyond the band; the describing function gives the gain of smaller
            # oscillations): the command that passes the desired flow through the secant
            du_dsy = J_mdot.ravel() / phi_u + J_u.ravel()
            gain = 1.0
        else:
            du_dsy = du_de * J_e.ravel() + J_u.ravel()
            # the inverse's slope in the flow, E / mdot (it is linear in each direction)
            gain = du_de * (e0 / mdot) * phi_u
        x[3] = u0
        # the hysteresis direction state is driven by the reference alone (model.hysteresis):
        # no loop signal reaches it, so it is no mode of the loop (at rest its eigenvalue is
        # exactly 1: it holds); the supervision's states feed nothing back while no threshold
        # is crossed (sg.SUPERVISION_STATE); the loop is analysed without them, held
        dropped = {"hys_dir", *sg.SUPERVISION_STATE}
        keep = [i for i, s in enumerate(sg.STATE) if s.name not in dropped]
        J_st = np.vstack([J_st[keep]])
        J_st = np.hstack([J_st[:, keep], J_st[:, ns:]])
        du_dsy = np.concatenate([du_dsy[keep], du_dsy[ns:]])
        ns = len(keep)
        Ap, Bp = self._plant_step_jacobian(x, u0, at_rest)
        Cp = np.zeros((2, 4))
        Cp[0, 1] = 1.0  # z
        Cp[1, 0] = 1.0  # p
        return LinearLoop(
            z,
            v,
            Ap,
            Bp,
            Cp,
            J_st[:, :ns],
            J_st[:, ns:],
            du_dsy[None, :ns],
            du_dsy[None, ns:],
            self.Ts,
            self.settings.delay_samples,
            u0,
            at_rest,
            float(gain),
        )

    def _desired_flow(self, st: np.ndarray, y: np.ndarray, ref: np.ndarray) -> float:
        diag = np.asarray(self.kernels.update(self.prm, self.gains, st, y, ref)[2]).ravel()
        return float(diag[sg.index(sg.DIAG, "mass_flow_des_kg_per_s")])

    @cached_property
    def _valve_slope_function(self) -> ca.Function:
        p, u = ca.SX.sym("p"), ca.SX.sym("u")
        lo, hi = bridge_voltages(self.params)
        real = valve_mass_flow(p, u, self.view)
        sec = (valve_mass_flow(p, hi, self.view) - valve_mass_flow(p, lo, self.view)) / (hi - lo)
        return ca.Function(
            "valve_slopes", [p, u], [ca.jacobian(real, u), ca.jacobian(real, p), sec]
        )

    def _valve_slopes(self, p: float, u: float, at_rest: bool) -> tuple[float, float]:
        """(d phi/dU, d phi/dp) of the valve at (p, U); at rest dU is the bridge's secant."""
        du, dp, sec = (float(o) for o in self._valve_slope_function(p, u))
        return (sec, 0.0) if at_rest else (du, dp)
