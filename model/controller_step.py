"""The fixed-rate controller step assembled from the equations, as CasADi functions (kernels).

One sample is ``ctrl_update`` -> table lookup -> ``ctrl_output``:

* ``ctrl_update(prm, gains, state, meas, ref)``: input checks, velocity estimate, observer
  output (eq. 32), state feedback + feed-forward (eq. 26, 34), weight/friction compensation,
  inverse force (eq. 21) with pressure limits, pressure-rate law (eq. 19), inverse flow (eq. 20),
  observer update (eq. 31, discretised), and the coordinates of the inverse valve table.
* the bilinear lookup of the inverse valve table (data, not an expression: done by the caller);
* ``ctrl_output(prm, u_table, status)``: voltage limits, fault override, final status.

The same kernels are evaluated by the Python reference (:mod:`pamgen.model.reference`) and printed
to C
(:mod:`codegen`).  Generation-time data (the table grid) is baked in as constants.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca

from pamgen.model import signals as sg
from pamgen.model.force_control import desired_pressure, inverse_flow, pressure_rate_command
from pamgen.model.gains import gain_size, gains_function, split_gains
from pamgen.model.muscle import piston_area
from pamgen.model.parameters import RigParams, runtime_fields
from pamgen.model.symbols import build_view, casadi_param_vector
from pamgen.model.valve_inverse import ValveTable, build_valve_table, flow_coordinate

#: |x| above this counts as non-finite (well inside float range, far beyond any physical value)
FINITE_LIMIT = 1.0e30
#: table values this close to a voltage limit count as saturated, V
SATURATION_TOL_V = 1.0e-6
#: table coordinate outputs of ctrl_update
COORDS = ("p_row", "p_frac", "s_col", "s_frac")


@dataclass(frozen=True)
class ControllerKernels:
    """CasADi functions of the controller and the table they index.

    Attributes
    ----------
    update, output, init, gains : casadi.Function
        The kernels (see module docstring); ``init(prm, gains, meas, ref) -> state`` and
        ``gains(prm) -> gains``.
    table : ValveTable
        Inverse valve table built at generation time.
    """

    update: ca.Function
    output: ca.Function
    init: ca.Function
    gains: ca.Function
    table: ValveTable


def _finite(x: Any) -> Any:
    return ca.fabs(x) <= FINITE_LIMIT


def _compensation_force(prm: Any, zdot_d: Any) -> Any:
    """F_com = m g + f_c tanh(zdot_d / eps_c): weight and Coulomb friction of the reference."""
    ld = prm.load
    return ld.mass_kg * ld.gravity_m_per_s2 + ld.coulomb_friction_N * ca.tanh(
        zdot_d / prm.controller.friction_comp_velocity_m_per_s
    )


def _table_coords(p: Any, mdot: Any, prm: Any, tab: ValveTable) -> list[Any]:
    rows, cols = tab.shape
    x_p = ca.fmin(ca.fmax((p - tab.p_min_Pa) / tab.p_step_Pa, 0.0), rows - 1.0)
    s = flow_coordinate(mdot, tab.mdot_max_kg_per_s, tab.knee)
    x_s = (ca.fmin(ca.fmax(s, -1.0), 1.0) + 1.0) / tab.s_step
    x_s = ca.fmin(ca.fmax(x_s, 0.0), cols - 1.0)
    i_p = ca.fmin(ca.floor(x_p), rows - 2.0)
    i_s = ca.fmin(ca.floor(x_s), cols - 2.0)
    return [i_p, x_p - i_p, i_s, x_s - i_s]


def _update(prm: Any, gains: Any, st: Any, y: Any, r: Any, tab: ValveTable) -> dict[str, Any]:
    """Symbolic body of ctrl_update; returns named outputs."""
    g = split_gains(gains)
    c = prm.controller
    z, p = y[0], y[1]
    zd, zd1, zd2, zd3 = r[0], r[1], r[2], r[3]
    # --- input checks (comparisons with NaN are false, so NaN fails every range test)
    nonfinite = ca.logic_not(_finite(z) * _finite(p))
    out_of_range = ca.logic_not(
        (z >= c.z_min_m) * (z <= c.z_max_m) * (p > 0) * (p <= c.pressure_valid_max_Pa)
    )
    ref_ok = (zd >= c.z_min_m) * (zd <= c.z_max_m) * _finite(zd1) * _finite(zd2) * _finite(zd3)
    state_ok = _finite(st[0])
    for i in range(1, len(sg.STATE)):
        state_ok = state_ok * _finite(st[i])
    fault = ca.logic_or(
        ca.logic_or(ca.logic_or(nonfinite, out_of_range), ca.logic_not(ref_ok)),
        ca.logic_not(state_ok),
    )
    # --- velocity estimate: current-form observer of the tracking error (model.velocity_estimator)
    T = c.sample_period_s
    xb0 = st[2] + T * st[3] + 0.5 * T * T * st[4]
    xb1 = st[3] + T * st[4]
    xb2 = st[4]
    innov = (z - zd) - xb0
    L = g["vel_gain"]
    xe = [xb0 + L[0] * innov, xb1 + L[1] * innov, xb2 + L[2] * innov]
    zdot_hat = zd1 + xe[1]
    # --- disturbance observer output, eq. (32)
    H2, H4 = g["H"]
    F_dis = st[0] + H2 * zdot_hat
    F_m = st[1] + H4 * zdot_hat
    # --- state feedback and feed-forward, eq. (26)-(27), (34); disturbance compensation
    K, V = g["K"], g["V"]
    F_ff = V[0] * zd + V[1] * zd1 + V[2] * zd2 + V[3] * zd3
    F_md = F_ff - (K[0] * F_m + K[1] * z + K[2] * zdot_hat) - F_dis
    F_com = _compensation_force(prm, zd1)
    F_d = F_md + F_com
    # --- inverse force with pressure limits, eq. (21)
    p_raw = desired_pressure(F_d, z, prm)
    p_d = ca.fmin(ca.fmax(p_raw, c.pressure_min_Pa), c.pressure_max_Pa)
    limited = ca.logic_or(p_raw < c.pressure_min_Pa, p_raw > c.pressure_max_Pa)
    # the observer is driven by the force command that the limited pressure can deliver
    u_eff = (p_d - prm.gas.ambient_pressure_Pa) * piston_area(z, prm) - F_com
    # --- pressure-rate law and inverse flow, eq. (19)-(20)
    nu = pressure_rate_command(p, p_d, z, zdot_hat, prm)
    mdot = inverse_flow(nu, p, z, zdot_hat, prm)
    # --- observer update, eq. (31) discretised (model.gains.observer_discretisation)
    ph, gm = g["obs_phi"], g["obs_gamma"]
    rho0 = ph[0] * st[0] + ph[1] * st[1] + gm[0] * u_eff + gm[1] * zdot_hat
    rho1 = ph[2] * st[0] + ph[3] * st[1] + gm[2] * u_eff + gm[3] * zdot_hat
    new_state = [rho0, rho1, *xe]
    diag = [F_md, F_d, p_d, nu, mdot, F_m, F_dis, zdot_hat]
    coords = _table_coords(p, mdot, prm, tab)

    def guard(x: Any, fallback: Any = 0.0) -> Any:
        return ca.if_else(fault, fallback, x)

    status = (
        2.0 * limited
        + 4.0 * nonfinite
        + 8.0 * ca.logic_and(out_of_range, ca.logic_not(nonfinite))
        + 16.0 * ca.logic_not(ref_ok)
        + 32.0 * ca.logic_not(state_ok)
    )
    return {
        "coords": ca.vertcat(*[guard(x) for x in coords]),
        "state": ca.vertcat(*[guard(x, st[i]) for i, x in enumerate(new_state)]),
        "diag": ca.vertcat(*[guard(x) for x in diag]),
        "status": ca.if_else(fault, status - 2.0 * limited, status),
    }


def _output(prm: Any, u_tab: Any, status: Any) -> tuple[Any, Any]:
    v = prm.valve
    u = ca.fmin(ca.fmax(u_tab, v.voltage_min_V), v.voltage_max_V)
    sat = ca.logic_or(
        u >= v.voltage_max_V - SATURATION_TOL_V, u <= v.voltage_min_V + SATURATION_TOL_V
    )
    fault = status >= 4.0
    return ca.if_else(fault, v.safe_voltage_V, u), ca.if_else(fault, status, status + sat)


def _init(prm: Any, gains: Any, y: Any, r: Any) -> Any:
    """State that starts the observer at the measured force and the reference velocity.

    With a non-finite measurement or reference (e.g. a sensor not ready at boot) the state is
    the finite neutral one (all zero) instead: a NaN must never enter the observer, where it
    would stay.
    """
    g = split_gains(gains)
    H2, H4 = g["H"]
    z, p = y[0], y[1]
    F_m0 = (p - prm.gas.ambient_pressure_Pa) * piston_area(z, prm) - _compensation_force(prm, r[1])
    ok = _finite(z) * _finite(p) * _finite(r[0]) * _finite(r[1])
    state = [-H2 * r[1], F_m0 - H4 * r[1], z - r[0], 0.0, 0.0]
    good = ok * _finite(state[0]) * _finite(state[1]) * _finite(state[2])
    return ca.vertcat(*[ca.if_else(good, x, 0.0) for x in state])


def build_kernels(params: RigParams) -> ControllerKernels:
    """Build all controller kernels for one parameter set (its table and grid).

    Parameters
    ----------
    params : RigParams
        Parameters; only the valve table is baked in, everything else stays a symbolic input.

    Returns
    -------
    ControllerKernels
        The CasADi functions and the table.
    """
    tab = build_valve_table(params)
    prm_vec, prm = casadi_param_vector()
    gains = ca.SX.sym("gains", gain_size())
    st = ca.SX.sym("state", len(sg.STATE))
    y = ca.SX.sym("meas", len(sg.MEAS))
    r = ca.SX.sym("ref", len(sg.REF))
    opts = {"live_variables": False}
    up = _update(prm, gains, st, y, r, tab)
    update = ca.Function(
        "ctrl_update",
        [prm_vec, gains, st, y, r],
        [up["coords"], up["state"], up["diag"], up["status"]],
        ["prm", "gains", "state", "meas", "ref"],
        ["coords", "state_next", "diag", "status"],
        opts,
    )
    u_tab, status = ca.SX.sym("u_table"), ca.SX.sym("status")
    u, st_out = _output(prm, u_tab, status)
    output = ca.Function(
        "ctrl_output",
        [prm_vec, u_tab, status],
        [u, st_out],
        ["prm", "u_table", "status"],
        ["u", "status_out"],
        opts,
    )
    init = ca.Function(
        "ctrl_init",
        [prm_vec, gains, y, r],
        [_init(prm, gains, y, r)],
        ["prm", "gains", "meas", "ref"],
        ["state"],
        opts,
    )
    gfun = gains_function()
    return ControllerKernels(update, output, init, gfun, tab)


def param_view_of(vec: Any) -> Any:
    """View of a flat parameter vector (numpy or SX) in the :mod:`pamgen.model.symbols` layout."""
    return build_view([vec[i] for i in range(len(runtime_fields()))])
