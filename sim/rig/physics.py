"""Physics of the independent truth plant in Python: the specification of its C (csrc/pam_rig.c).

Written from the paper (eq. 1-3, 7, 8, 12, 14) and the literature, not from the controller's
model; every effect is described in ``docs/simulation.md``.  State (:data:`~.params.STATES`):

``x = [p (Pa), z (m), zdot (m/s), spool (V), spool_rate (V/s), hys (1), p_sensor (Pa)]``

* gas: ideal gas + polytropic change, ``dp/dt = chi/V (R T mdot - p dV/dz zdot)`` (eq. 3);
* valve: spool position ``spool`` (volts of the set point it follows) by a first-order lag or a
  second-order system; dead zone with shifted zero; orifice areas ``c u_e`` (eq. 4) to supply
  or exhaust, plus an always-open leakage area on both sides; orifice flow by Saint-Venant
  (eq. 5, choked below b*) or ISO 6358 (sonic conductance C, critical ratio b, elliptic
  subsonic branch); laminar (linear) above the pressure ratio ``r_lam``; reverse flow allowed;
* trolley: ``m zddot = F_m (1 - alpha h) - F_f - m g`` (eq. 8) with ``F_m = (p - p0) A(z)``
  (eq. 12), ``A(z)`` the fifth-order polynomial (eq. 14) times ``1 + a sin(k (z - z0) + phi)``
  (shape error), the Dahl hysteresis state ``dh/dt = (zdot - |zdot| h)/delta`` and
  friction eq. 9 or Stribeck ``(F_c + (F_s - F_c) exp(-(zdot/v_s)^2)) tanh(zdot/eps) + f_v zdot``;
* pressure sensor: ``dp_s/dt = (p - p_s)/tau_s`` (when ``tau_s > 0``), offset added on reading;
* end stop and brake: the trolley rests on the end stop ``z_stop`` (the fully deflated muscle)
  while nothing lifts it, and an engaged holding brake holds it where it is (any force).

Everything is scalar ``math`` code: readable, and fast enough for
:func:`scipy.integrate.solve_ivp` at tight tolerance (:mod:`pamgen.sim.rig.reference`).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from pamgen.sim.rig.params import NAMES, RigVector


class RigPhysics:
    """The right-hand side, measurement and rest state of one independent plant.

    Parameters
    ----------
    rig : RigVector
        Parameters (:func:`pamgen.sim.rig.params.build_rig`).
    """

    def __init__(self, rig: RigVector) -> None:
        # plain attributes (a namespace of floats) for speed under solve_ivp
        self.rig = SimpleNamespace(**{n: float(v) for n, v in zip(NAMES, rig.values, strict=True)})
        self.vector = rig
        r = self.rig
        self.b = [r.b0, r.b1, r.b2, r.b3]
        self.c = [r.c0, r.c1, r.c2, r.c3, r.c4, r.c5]
        eta = r.eta
        self.inv_eta = 1.0 / eta
        self.bstar = (2.0 / (eta + 1.0)) ** (eta / (eta - 1.0))
        k = 2.0 * eta / (r.R * (eta - 1.0))
        # flow per unit area and upstream pressure, at the two upstream temperatures
        if r.flow_model == 0.0:
            self.k_supply, self.k_muscle = math.sqrt(k / r.T_s), math.sqrt(k / r.T)
        else:
            per_area = r.iso_C / r.valve_c * r.rho0
            self.k_supply = per_area * math.sqrt(r.T0 / r.T_s)
            self.k_muscle = per_area * math.sqrt(r.T0 / r.T)
        self.shape_star = self._sv_inner(self.bstar)
        self.shape_lam = self.flow_shape(r.r_lam, laminar=False)

    # --- valve ---------------------------------------------------------------------------
    def _sv_inner(self, ratio: float) -> float:
        """sqrt(r^(2/eta) - r^((eta+1)/eta)) with one log and one exp."""
        q = math.exp(math.log(ratio) * self.inv_eta)  # r^(1/eta)
        return math.sqrt(max(q * q - ratio * q, 0.0))

    def flow_shape(self, ratio: float, laminar: bool = True) -> float:
        """Normalised orifice flow ``f(r)`` of the downstream/upstream ratio ``r`` in [0, 1].

        Saint-Venant: ``sqrt(r^(2/eta) - r^((eta+1)/eta))``, constant below b*;
        ISO 6358: ``sqrt(1 - ((r - b)/(1 - b))^2)``, 1 below b.  Above ``r_lam`` (when
        ``laminar``) the straight line to 0 at r = 1.
        """
        rig = self.rig
        if ratio >= 1.0:
            return 0.0
        if laminar and ratio > rig.r_lam:
            return self.shape_lam * (1.0 - ratio) / (1.0 - rig.r_lam)
        if rig.flow_model == 0.0:
            return self.shape_star if ratio <= self.bstar else self._sv_inner(ratio)
        if ratio <= rig.iso_b:
            return 1.0
        x = (ratio - rig.iso_b) / (1.0 - rig.iso_b)
        return math.sqrt(1.0 - x * x)

    def port_flow(self, area: float, p_res: float, res_is_supply: bool, p: float) -> float:
        """Mass flow into the muscle through ``area`` from a reservoir at ``p_res``, kg/s.

        Upstream temperature: the supply's when the supply feeds the muscle, the muscle's (=
        ambient) otherwise.  Negative when the muscle pressure is the higher one.
        """
        if area <= 0.0:
            return 0.0
        if p_res >= p:
            k = self.k_supply if res_is_supply else self.k_muscle
            return area * p_res * k * self.flow_shape(p / p_res)
        return -area * p * self.k_muscle * self.flow_shape(p_res / p)

    def open_voltage(self, spool: float) -> float:
        """Signed spool travel beyond the dead zone, V (positive: to supply)."""
        r = self.rig
        s = min(max(spool, r.u_min), r.u_max)
        du = s - r.u_zero
        return max(du - r.u_half, 0.0) + min(du + r.u_half, 0.0)

    def valve_flow(self, p: float, spool: float) -> float:
        """Net mass flow into the muscle at pressure ``p`` and spool position ``spool``, kg/s."""
        r = self.rig
        ue = self.open_voltage(spool)
        a_sup = r.valve_c * max(ue, 0.0) + r.leak_area
        a_exh = r.valve_c * max(-ue, 0.0) + r.leak_area
        return self.port_flow(a_sup, r.ps, True, p) + self.port_flow(a_exh, r.p0, False, p)

    # --- muscle and trolley ---------------------------------------------------------------
    def volume(self, z: float) -> tuple[float, float]:
        """V(z) (m^3) and dV/dz (m^2)."""
        b = self.b
        return (
            b[0] + z * (b[1] + z * (b[2] + z * b[3])),
            b[1] + z * (2.0 * b[2] + z * 3.0 * b[3]),
        )

    def area(self, z: float) -> float:
        """Virtual piston area A(z) with the shape error, m^2."""
        c, r = self.c, self.rig
        poly = c[0] + z * (c[1] + z * (c[2] + z * (c[3] + z * (c[4] + z * c[5]))))
        if r.shape_amp == 0.0:
            return poly
        return poly * (1.0 + r.shape_amp * math.sin(r.shape_k * (z - r.shape_z0) + r.shape_phase))

    def friction(self, zdot: float) -> float:
        """Bearing friction opposing the motion, N."""
        r = self.rig
        level = r.fc
        if r.friction_model != 0.0:
            level = r.fc + (r.fs - r.fc) * math.exp(-((zdot / r.vs) ** 2))
        return level * math.tanh(zdot / r.eps) + r.fv * zdot

    def muscle_force(self, p: float, z: float, hys: float) -> float:
        """Force the muscle delivers: (p - p0) A(z) minus the hysteresis share, N."""
        fm = (p - self.rig.p0) * self.area(z)
        return fm - self.rig.hys_alpha * max(fm, 0.0) * hys

    def rhs(
        self, x: np.ndarray | list[float], u_cmd: float, mass: float, braked: bool = False
    ) -> list[float]:
        """dx/dt for the held valve command ``u_cmd`` (V) and moving mass ``mass`` (kg).

        ``braked``: a holding brake holds the trolley (z and zdot do not change).  Without it
        the trolley rests on the end stop ``z_stop`` while nothing lifts it (z <= z_stop,
        zdot <= 0 and a free acceleration <= 0).
        """
        r = self.rig
        p, z, zd, xs, vs, h, pm = (float(v) for v in x)
        u = min(max(u_cmd, r.u_min), r.u_max)
        if r.spool_model == 0.0:
            dxs, dvs = (u - xs) / r.spool_tau, 0.0
        else:
            dxs = vs
            dvs = r.spool_wn * (r.spool_wn * (u - xs) - 2.0 * r.spool_zeta * vs)
        vol, dvol = self.volume(z)
        dp = r.chi / vol * (r.R * r.T * self.valve_flow(p, xs) - p * dvol * zd)
        zdd = (self.muscle_force(p, z, h) - self.friction(zd)) / mass - r.g
        dh = (zd - abs(zd) * h) / r.hys_delta if r.hys_alpha > 0.0 else 0.0
        dpm = (p - pm) / r.sens_tau if r.sens_tau > 0.0 else 0.0
        dz = zd
        if braked or (z <= r.z_stop and zd <= 0.0 and zdd <= 0.0):
            dz, zdd = 0.0, 0.0
        return [dp, dz, zdd, dxs, dvs, dh, dpm]

    def project(self, x: np.ndarray, braked: bool = False) -> np.ndarray:
        """The state with its constraints: z >= z_stop (an inelastic impact), braked zdot = 0."""
        y = np.array(x, float)
        if y[1] < self.rig.z_stop:
            y[1], y[2] = self.rig.z_stop, max(y[2], 0.0)
        if braked:
            y[2] = 0.0
        return y

    # --- sensors and rest -----------------------------------------------------------------
    def measure(self, x: np.ndarray, noise_Pa: float) -> tuple[float, float]:
        """Encoder position (m) and pressure reading (Pa) of state ``x``."""
        r = self.rig
        q = r.enc_res
        z = float(x[1]) / q
        z_meas = q * (math.floor(z) if r.enc_floor != 0.0 else math.floor(z + 0.5))
        p = float(x[6]) if r.sens_tau > 0.0 else float(x[0])
        return z_meas, p + r.sens_offset + noise_Pa

    def rest_state(self, z0: float, mass: float | None = None) -> np.ndarray:
        """State at rest at ``z0``: the pressure whose force holds the weight.

        ``(p - p0) A(z0) = m g`` (hysteresis state 0, spool at the valve's zero), limited to
        the supply pressure: a plant that the supply cannot hold starts at ``ps`` and sinks.
        """
        r = self.rig
        m = r.mass if mass is None else mass
        a = self.area(z0)
        p = r.ps if a <= 0.0 else min(r.p0 + m * r.g / a, r.ps)
        return np.array([p, z0, 0.0, r.u_zero, 0.0, 0.0, p])
