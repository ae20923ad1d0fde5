"""Controller gains as functions of the parameters: the analytic design made numeric.

:data:`GAIN_FIELDS` is the single definition of the gain vector (and of the C ``pam_gains_t``
struct).  :func:`gain_expressions` evaluates the SymPy design of :mod:`pamgen.model.outer_loop` and
:mod:`pamgen.model.velocity_estimator` on a parameter view and discretises the disturbance observer
exactly (zero-order hold) in closed form:

    Phi   = exp(F Ts) = I + expm1(O1 Ts) I + r2 (F - O1 I)            (Putzer, 2x2)
    r2    = (e^{O1 Ts} - e^{O2 Ts}) / (O1 - O2) = Ts e^{(O1+O2) Ts/2} sinhc((O1 - O2) Ts/2)
    Gamma = F^-1 (Phi - I) [G_u, E_z']

``sinhc(x) = sinh(x)/x`` removes the 0/0 of repeated observer poles, ``expm1`` the cancellation of
``Phi - I`` for small Ts.  The eigenvalues of F are O1, O2 by construction (coefficient matching).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import casadi as ca

from pamgen.model.derivation_cache import disk_cached
from pamgen.model.envelope import BOUND_NAMES, plausibility_bounds
from pamgen.model.parameters import flatten
from pamgen.model.symbols import casadi_param_vector, sympy_to_casadi

if TYPE_CHECKING:  # SymPy (the analytic design) is imported where the gains are derived
    import sympy as sp

#: below this |x| sinhc uses its Taylor polynomial 1 + x^2/6 (error < x^4/120)
_SINHC_SERIES_BELOW = 1.0e-4


@dataclass(frozen=True)
class GainField:
    """One named block of the gain vector."""

    name: str
    length: int
    unit: str
    doc: str


GAIN_FIELDS: tuple[GainField, ...] = (
    GainField("K", 3, "1, N/m, N s/m", "state feedback [K1 K2 K3] on [F_m z zdot] (eq. 27)"),
    GainField("V", 4, "N/m, N s/m, N s^2/m, N s^3/m", "feed-forward [V0..V3] (eq. 34, 37)"),
    GainField("H", 2, "N s/m, N s/m", "observer gains [H2 H4] (eq. 33); H1 = H3 = 0"),
    GainField("obs_phi", 4, "1 (row-major)", "discrete observer transition exp(F Ts)"),
    GainField(
        "obs_gamma",
        4,
        "1, N s/m (row-major)",
        "discrete observer input matrix, columns [u (N), zdot (m/s)]",
    ),
    GainField("vel_gain", 3, "1, 1/s, 1/s^2", "velocity estimator correction gain L"),
    GainField(
        "plaus",
        len(BOUND_NAMES),
        ", ".join(u for _, u in BOUND_NAMES),
        "plausibility bounds [" + ", ".join(n for n, _ in BOUND_NAMES) + "] (model.envelope)",
    ),
    GainField(
        "vel_pred_err",
        1,
        "m",
        "largest prior-prediction error of the velocity estimator for any motion within the"
        " jerk bound: 2 j_max (Ts / (1 - zeta))^3 (model.velocity_estimator)",
    ),
)


#: a design parameter at or beyond this magnitude counts as non-finite (in both precisions)
DESIGN_FINITE_LIMIT = 1.0e30

#: status bits of the C ``<prefix>_gains_compute``: (name, bit, meaning); 0 means usable gains
GAIN_STATUS_BITS: tuple[tuple[str, int, str], ...] = (
    (
        "BAD_DESIGN",
        1,
        "a design parameter breaks its sign rule (m, Kp, Ts > 0, f_v >= 0, Kp Ts < 1, "
        "every pole < 0) or is not finite (NaN, |x| >= 1e30)",
    ),
    *(
        (
            f"BAD_{g.name.upper()}",
            2 << i,
            f"a gain of {g.name} is not finite or not a normal number of the real type",
        )
        for i, g in enumerate(GAIN_FIELDS)
    ),
)


def gain_size() -> int:
    """Total number of scalars in the gain vector."""
    return sum(g.length for g in GAIN_FIELDS)


def split_gains(vec: Any) -> dict[str, list[Any]]:
    """Split a flat gain vector (list, numpy array or SX) into its named blocks.

    Parameters
    ----------
    vec : sequence
        Flat gains in :data:`GAIN_FIELDS` order.

    Returns
    -------
    dict
        Block name to list of elements.
    """
    out: dict[str, list[Any]] = {}
    i = 0
    for g in GAIN_FIELDS:
        out[g.name] = [vec[i + j] for j in range(g.length)]
        i += g.length
    return out


def sinhc(x: Any) -> Any:
    """sinh(x)/x with the removable singularity at 0 handled (CasADi expression)."""
    small = ca.fabs(x) < _SINHC_SERIES_BELOW
    safe_x = ca.if_else(small, 1.0, x)
    return ca.if_else(small, 1.0 + x * x / 6.0, ca.sinh(safe_x) / safe_x)


def _design_values(prm: Any) -> list[Any]:
    c = prm.controller
    return [
        prm.load.mass_kg,
        prm.load.viscous_friction_Ns_per_m,
        c.force_loop_gain_per_s,
        *c.tracking_poles_per_s,
        *c.observer_poles_per_s,
    ]


def _to_ca(expr: sp.Expr, prm: Any) -> Any:
    # deferred: importing it at the top would load SymPy with this module
    from pamgen.model import outer_loop as ol

    return sympy_to_casadi(expr, ol.design_symbols(), _design_values(prm))


def observer_discretisation(prm: Any) -> tuple[list[list[Any]], list[list[Any]]]:
    """Exact ZOH discretisation of the reduced-order observer (eq. 31) in closed form.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view with CasADi elements.

    Returns
    -------
    phi, gamma : list of list of casadi.SX
        2x2 transition matrix and 2x2 input matrix (columns: u in N, zdot in m/s).
    """
    # deferred: importing it at the top would load SymPy with this module
    from pamgen.model import outer_loop as ol

    d = ol.outer_loop_design()
    T = prm.controller.sample_period_s
    o1, o2 = prm.controller.observer_poles_per_s
    F = [[_to_ca(d.F_obs[i, j], prm) for j in range(2)] for i in range(2)]
    G = [[_to_ca(d.G_u[i, 0], prm), _to_ca(d.E_obs[i, 1], prm)] for i in range(2)]
    r2 = T * ca.exp(0.5 * (o1 + o2) * T) * sinhc(0.5 * (o1 - o2) * T)
    em1 = ca.expm1(o1 * T)
    # Phi - I = expm1(O1 T) I + r2 (F - O1 I)
    dphi = [
        [(em1 if i == j else 0.0) + r2 * (F[i][j] - (o1 if i == j else 0.0)) for j in range(2)]
        for i in range(2)
    ]
    phi = [[(1.0 if i == j else 0.0) + dphi[i][j] for j in range(2)] for i in range(2)]
    det = F[0][0] * F[1][1] - F[0][1] * F[1][0]
    finv = [[F[1][1] / det, -F[0][1] / det], [-F[1][0] / det, F[0][0] / det]]
    m = [[finv[i][0] * dphi[0][j] + finv[i][1] * dphi[1][j] for j in range(2)] for i in range(2)]
    gamma = [[m[i][0] * G[0][j] + m[i][1] * G[1][j] for j in range(2)] for i in range(2)]
    return phi, gamma


def gain_expressions(prm: Any) -> list[Any]:
    """All gains, flat in :data:`GAIN_FIELDS` order, as CasADi expressions of the parameters.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view with CasADi elements.

    Returns
    -------
    list of casadi.SX
        K, V, H, obs_phi, obs_gamma, vel_gain, plaus, vel_pred_err.
    """
    # deferred: importing it at the top would load SymPy with this module
    import sympy as sp

    # deferred: importing it at the top would load SymPy with this module
    from pamgen.model import outer_loop as ol

    # deferred: importing it at the top would load SymPy with this module
    from pamgen.model import velocity_estimator as ve

    d = ol.outer_loop_design()
    K = [_to_ca(d.K[0, i], prm) for i in range(3)]
    V = [_to_ca(d.V[0, i], prm) for i in range(4)]
    H = [_to_ca(d.H[0, 1], prm), _to_ca(d.H[1, 1], prm)]
    phi, gamma = observer_discretisation(prm)
    T = prm.controller.sample_period_s
    # q = 1 - zeta = -expm1(lambda Ts): the gains are polynomials in q without cancellation
    q = sp.Symbol("q")
    Lq = sp.expand(ve.velocity_estimator_gain().subs(ve.zeta, 1 - q))
    q_v = -ca.expm1(prm.controller.velocity_observer_pole_per_s * T)
    L = [sympy_to_casadi(sp.horner(Lq[i], q), [q, ve.Ts], [q_v, T]) for i in range(3)]
    flat = [*K, *V, *H, *phi[0], *phi[1], *gamma[0], *gamma[1], *L]
    bounds = plausibility_bounds(prm)
    flat += bounds.as_list()
    # the true jerk and the reference's (which the estimator assumes) each within j_max
    s_q = sp.factor(ve.prediction_error_gain().subs(ve.zeta, 1 - q))
    flat.append(2.0 * bounds.jerk_m_per_s3 * sympy_to_casadi(s_q, [q, ve.Ts], [q_v, T]))
    if len(flat) != gain_size():
        raise RuntimeError("gain layout and GAIN_FIELDS disagree")
    return flat


@disk_cached
def gains_function() -> ca.Function:
    """CasADi function ``gains(prm) -> gains`` over the flat parameter vector.

    Built once per model source (the SymPy design takes a second): then read from the disk
    cache (:mod:`pamgen.model.derivation_cache`), without importing SymPy.

    Returns
    -------
    casadi.Function
        Flat gains in :data:`GAIN_FIELDS` order.
    """
    vec, prm = casadi_param_vector()
    return ca.Function(
        "gains",
        [vec],
        [ca.vertcat(*gain_expressions(prm))],
        ["prm"],
        ["gains"],
        {"live_variables": False},
    )


def design_valid(prm: Any) -> Any:
    """1 when the design parameters the gains are computed from obey their sign rules, else 0.

    The rules of :mod:`pamgen.model.param_rules` that the gain formulas rest on: m > 0,
    f_v >= 0, Kp > 0, Ts > 0, Kp Ts < 1 (eq. 19 sampled) and every tracking, observer and
    velocity-estimator pole < 0, each of them finite (``|x| <`` :data:`DESIGN_FINITE_LIMIT`:
    an infinite pole can give finite, meaningless gains).  A NaN anywhere makes it 0 (every
    comparison is false).

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view with CasADi elements.

    Returns
    -------
    casadi.SX
        1 or 0.
    """
    c, ld = prm.controller, prm.load
    design = [
        ld.mass_kg,
        ld.viscous_friction_Ns_per_m,
        c.force_loop_gain_per_s,
        c.sample_period_s,
        *c.tracking_poles_per_s,
        *c.observer_poles_per_s,
        c.velocity_observer_pole_per_s,
    ]
    conds = [
        *(ca.fabs(x) < DESIGN_FINITE_LIMIT for x in design),
        ld.mass_kg > 0,
        ld.viscous_friction_Ns_per_m >= 0,
        c.force_loop_gain_per_s > 0,
        c.sample_period_s > 0,
        c.force_loop_gain_per_s * c.sample_period_s < 1,
        *(x < 0 for x in c.tracking_poles_per_s),
        *(x < 0 for x in c.observer_poles_per_s),
        c.velocity_observer_pole_per_s < 0,
    ]
    ok = conds[0]
    for x in conds[1:]:
        ok = ca.logic_and(ok, x)
    return ok


@disk_cached
def gains_status_function() -> ca.Function:
    """CasADi function ``gains(prm) -> (gains, design_ok)`` of the C ``gains_compute`` kernel.

    Built once per model source and then read from the disk cache, like :func:`gains_function`.

    Returns
    -------
    casadi.Function
        Flat gains in :data:`GAIN_FIELDS` order and :func:`design_valid`.
    """
    vec, prm = casadi_param_vector()
    return ca.Function(
        "gains_status",
        [vec],
        [ca.vertcat(*gain_expressions(prm)), design_valid(prm)],
        ["prm"],
        ["gains", "design_ok"],
        {"live_variables": False},
    )


def numeric_gains(params: Any) -> dict[str, list[float]]:
    """Gains of a parameter set as named blocks of floats.

    Parameters
    ----------
    params : RigParams
        Parameter set.

    Returns
    -------
    dict
        :data:`GAIN_FIELDS` name to list of float.
    """
    vec = [float(x) for x in gains_function()(flatten(params)).full().ravel()]
    return split_gains(vec)
