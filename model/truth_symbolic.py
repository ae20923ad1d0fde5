"""Symbolic truth plant: the CasADi SX functions that integrate and measure the simulated rig.

The right-hand side is eq. (15) (:mod:`pamgen.model.plant`) at the spool voltage plus the
first-order
spool lag; the functions are built with ``live_variables`` off so the same graph can be printed
to C for a closed loop in C:

* ``truth_rhs(x, u_cmd, prm, mass, tau_spool) -> xdot`` with ``x = [p, z, zdot, u_spool]``;
* ``truth_step(x, u_cmd, prm, mass, tau_spool, Ts) -> x_next``, ``n`` RK4 steps of ``Ts/n``
  (``n = 1``: one classical RK4 step of length ``Ts``, the kernel for a C loop of substeps);
* ``truth_measure(x, noise_p, resolution) -> [z_meas, p_meas]``.

:mod:`pamgen.model.truth_plant` (the public entry point) re-exports everything here.
"""

from __future__ import annotations

from functools import cache

import casadi as ca

from pamgen.model.plant import pressure_rate, trolley_acceleration
from pamgen.model.symbols import casadi_param_vector
from pamgen.model.valve_flow import valve_mass_flow

#: truth state names and units
TRUTH_STATES: tuple[tuple[str, str], ...] = (
    ("p", "Pa"),
    ("z", "m"),
    ("zdot", "m/s"),
    ("u_spool", "V"),
)


class TruthPlantError(ValueError):
    """Invalid truth-plant configuration, state or operating point."""


def truth_rhs_expr(x: ca.SX, u_cmd: ca.SX, prm: object, mass: ca.SX, tau: ca.SX) -> ca.SX:
    """Truth right-hand side: eq. (15) at the spool voltage, plus the spool lag.

    Parameters
    ----------
    x : casadi.SX
        ``[p (Pa, absolute), z (m), zdot (m/s), u_spool (V)]``.
    u_cmd : casadi.SX
        Commanded valve voltage, V (saturated to the valve's range here).
    prm : SimpleNamespace
        Parameter view (:mod:`pamgen.model.symbols`).
    mass : casadi.SX
        Moving mass, kg (overrides ``prm.load.mass_kg``).
    tau : casadi.SX
        Spool time constant, s.

    Returns
    -------
    casadi.SX
        ``[dp/dt, dz/dt, d2z/dt2, du_spool/dt]``.

    """
    p, z, zdot, u_s = x[0], x[1], x[2], x[3]
    v = prm.valve
    u_sat = ca.fmin(ca.fmax(u_cmd, v.voltage_min_V), v.voltage_max_V)
    mdot = valve_mass_flow(p, u_s, prm)
    return ca.vertcat(
        pressure_rate(p, z, zdot, mdot, prm),
        zdot,
        trolley_acceleration(p, z, zdot, prm, mass),
        (u_sat - u_s) / tau,
    )


def _symbols() -> tuple[ca.SX, ca.SX, ca.SX, object, ca.SX, ca.SX]:
    x = ca.SX.sym("x", len(TRUTH_STATES))
    u = ca.SX.sym("u_cmd")
    prm_vec, prm = casadi_param_vector()
    return x, u, prm_vec, prm, ca.SX.sym("mass"), ca.SX.sym("tau_spool")


def _rk4(x: ca.SX, u: ca.SX, prm: object, mass: ca.SX, tau: ca.SX, h: ca.SX) -> ca.SX:
    k1 = truth_rhs_expr(x, u, prm, mass, tau)
    k2 = truth_rhs_expr(x + 0.5 * h * k1, u, prm, mass, tau)
    k3 = truth_rhs_expr(x + 0.5 * h * k2, u, prm, mass, tau)
    k4 = truth_rhs_expr(x + h * k3, u, prm, mass, tau)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


_IN = ["x", "u_cmd", "prm", "mass", "tau_spool"]
_OPTS = {"live_variables": False}


@cache
def build_truth_rhs() -> ca.Function:
    """CasADi function ``truth_rhs(x, u_cmd, prm, mass, tau_spool) -> xdot``.

    Returns
    -------
    casadi.Function
        SX function; ``prm`` in the :func:`pamgen.model.parameters.runtime_fields` layout.

    """
    x, u, prm_vec, prm, mass, tau = _symbols()
    return ca.Function(
        "truth_rhs",
        [x, u, prm_vec, mass, tau],
        [truth_rhs_expr(x, u, prm, mass, tau)],
        _IN,
        ["xdot"],
        _OPTS,
    )


@cache
def build_truth_step(substeps: int = 10) -> ca.Function:
    """CasADi function ``truth_step(x, u_cmd, prm, mass, tau_spool, Ts) -> x_next``.

    Parameters
    ----------
    substeps : int
        Number of RK4 steps of length ``Ts / substeps`` (unrolled in the graph); with 1 the
        function is a single RK4 step of length ``Ts``.

    Returns
    -------
    casadi.Function
        SX function advancing the truth over one control period, inputs held.

    """
    if substeps < 1:
        raise TruthPlantError(f"substeps must be >= 1, got {substeps!r}")
    x, u, prm_vec, prm, mass, tau = _symbols()
    ts = ca.SX.sym("Ts")
    h = ts / substeps
    xn = x
    for _ in range(substeps):
        xn = _rk4(xn, u, prm, mass, tau, h)
    return ca.Function(
        "truth_step", [x, u, prm_vec, mass, tau, ts], [xn], [*_IN, "Ts"], ["x_next"], _OPTS
    )


@cache
def build_truth_measure(quantisation: str = "round") -> ca.Function:
    """CasADi function ``truth_measure(x, noise_p, resolution) -> [z_meas, p_meas]``.

    Parameters
    ----------
    quantisation : {"round", "floor"}
        ``round``: ``q floor(z/q + 1/2)``; ``floor``: ``q floor(z/q)``.

    Returns
    -------
    casadi.Function
        SX function; ``p_meas = p + noise_p``.

    """
    if quantisation not in ("round", "floor"):
        raise TruthPlantError(f"quantisation must be 'round' or 'floor', got {quantisation!r}")
    x = ca.SX.sym("x", len(TRUTH_STATES))
    noise, q = ca.SX.sym("noise_p"), ca.SX.sym("resolution")
    offset = 0.5 if quantisation == "round" else 0.0
    z_meas = q * ca.floor(x[1] / q + offset)
    return ca.Function(
        "truth_measure",
        [x, noise, q],
        [ca.vertcat(z_meas, x[0] + noise)],
        ["x", "noise_p", "resolution"],
        ["meas"],
        _OPTS,
    )
