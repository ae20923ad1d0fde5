"""Velocity estimation from the quantised encoder: a discrete tracking-error observer.

The rig measures position only.  Differentiating the 1 um encoder would inject 1 mm/s steps, so
the controller estimates the *tracking error* e = z - z_d with a current-form Luenberger observer
of the exactly discretised (ZOH) triple integrator x_e = [e, e', e''] (e''' modelled as zero):

    predict   x_bar = Phi x_hat[k-1]
    correct   x_hat[k] = x_bar + L (e[k] - c x_bar),    c = [1 0 0]

and forms zdot_hat = zdot_d + e'_hat.  The reference velocity is exact and smooth, so the filter
only has to follow the small, slow error: its lag acts on millimetres, not on the whole move.
The error dynamics (I - L c) Phi have a triple eigenvalue zeta = exp(lambda Ts); L follows from
coefficient matching (SymPy), see :func:`velocity_estimator_gain`.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import sympy as sp

Ts = sp.Symbol("T_s", positive=True)
zeta = sp.Symbol("zeta", positive=True)
_z = sp.Symbol("z")


def velocity_model_transition(T: sp.Expr = Ts) -> sp.Matrix:
    """Exact ZOH transition matrix of the triple integrator over one sample.

    Parameters
    ----------
    T : sympy.Expr
        Sample period, s.

    Returns
    -------
    sympy.Matrix
        exp([[0,1,0],[0,0,1],[0,0,0]] T).
    """
    return sp.Matrix([[1, T, T**2 / 2], [0, 1, T], [0, 0, 1]])


@lru_cache(maxsize=1)
def velocity_estimator_gain() -> sp.Matrix:
    """Correction gain L placing all eigenvalues of (I - L c) Phi at zeta.

    Cached on disk like :func:`pamgen.model.outer_loop.outer_loop_design`.

    Returns
    -------
    sympy.Matrix
        3x1 gain in terms of ``zeta`` (discrete pole, 1) and ``T_s`` (s); units 1, 1/s, 1/s^2.
    """
    from pamgen.model.derivation_cache import cached

    return cached("velocity_estimator_gain", [Path(__file__)], derive_velocity_estimator_gain)


def derive_velocity_estimator_gain() -> sp.Matrix:
    """The derivation behind :func:`velocity_estimator_gain` (never cached)."""
    phi = velocity_model_transition()
    ls = sp.symbols("L1:4")
    L = sp.Matrix(ls)
    c = sp.Matrix([[1, 0, 0]])
    closed = (sp.eye(3) - L * c) * phi
    eqs = sp.Poly(sp.expand((_z * sp.eye(3) - closed).det() - (_z - zeta) ** 3), _z).all_coeffs()
    sol = sp.solve(eqs, ls, dict=True)
    if len(sol) != 1:
        raise ArithmeticError("velocity estimator gain is not unique")
    return sp.simplify(L.subs(sol[0]))
