"""Muscle-force hysteresis in the controller: the direction state and the inverse force (issue 16).

The identification (:mod:`pamgen.identify.effects`) finds that the muscle delivers

    F_m = (p - p0) A(z) (1 - alpha h),                                              (H1)

``h`` in [-1, 1] the direction of the last motion: ``+1`` contracting (rising), ``-1``
extending.  A real muscle's ``h`` is a state (Dahl's model, the independent plant's
:mod:`pamgen.sim.rig.physics`): after a reversal it moves to the new direction over a travel
``delta``, and at rest it *keeps* its value,

    dh/dt = (v - |v| h) / delta.                                                    (H2)

The controller needs ``h`` for the inverse force (eq. 21 with H1).  Its direction signal is
(H2) driven by the **reference velocity** ``v = zdot_d``, not by the measured motion:

* it does not chatter at standstill: the reference is exact (no encoder counts, no noise),
  and with ``zdot_d = 0`` (H2) holds ``h`` (``dh/dt = 0``) exactly;
* it keeps the memory of the last direction at rest, as the muscle does: a memoryless sign
  (``tanh(zdot_d / w)``, as the Coulomb compensation uses) returns to 0 at every stop while
  the muscle's ``h`` stays at +-1, so the compensation would step by ``alpha F_m`` (27 N at
  90 kg, 3 %) in the last milliseconds of every move -- exactly where the static accuracy is
  measured;
* the tracked motion follows the reference within the tracking error (1-2 mm in motion, a few
  um at rest), so both directions agree except within a few ``delta`` of a reversal.

Over one sample of period ``T`` with the reference velocity held, (H2) has the exact solution

    h+ = s + (h - s) exp(-|v| T / delta),   s = sign(v),                           (H3)

which stays in [-1, 1] for any step (no stability limit).  The inverse of (H1) for the
desired pressure, derived by :func:`inverse_force_sympy`, is

    p_d = F_d / (A(z) (1 - alpha h)) + p0.                                          (H4)

With ``alpha = 0`` each expression is the paper's exactly (a factor 1.0, a term 0.0).
"""

from __future__ import annotations

from typing import Any

import casadi as ca


def direction_next(h: Any, v_ref: Any, T: Any, delta: Any) -> Any:
    """Direction state after one sample, the exact solution (H3) of (H2).

    Parameters
    ----------
    h : casadi.SX or float
        Direction state now, in [-1, 1].
    v_ref : casadi.SX or float
        Reference velocity of the sample, m/s.
    T : casadi.SX or float
        Sample period, s.
    delta : casadi.SX or float
        Dahl length of the muscle's hysteresis, m.

    Returns
    -------
    casadi.SX
        ``h`` at the end of the sample (``h`` itself when ``v_ref = 0``).
    """
    s = ca.sign(v_ref)
    return s + (h - s) * ca.exp(-ca.fabs(v_ref) * T / delta)


def hysteresis_factor(h: Any, prm: Any) -> Any:
    """Share of ``(p - p0) A(z)`` the muscle delivers, ``1 - alpha h`` of (H1), 1."""
    return 1.0 - prm.muscle.hysteresis_fraction * h


def inverse_force_sympy() -> tuple[Any, Any]:
    """Derive the inverse of (H1) for the pressure with SymPy.

    Returns
    -------
    solution : sympy.Expr
        ``p`` that makes (H1) deliver ``F`` (the unique root: (H1) is linear in ``p``).
    chosen : sympy.Expr
        The form (H4) the kernels evaluate; ``simplify(solution - chosen) == 0``.

    Raises
    ------
    ArithmeticError
        If SymPy does not find exactly one root equal to (H4).
    """
    # deferred: importing it at the top would load SymPy with this module
    import sympy as sp

    F, p, p0, alpha, h = sp.symbols("F p p0 alpha h", real=True)
    A = sp.Symbol("A", positive=True)
    roots = sp.solve(sp.Eq(F, (p - p0) * A * (1 - alpha * h)), p)
    chosen = F / (A * (1 - alpha * h)) + p0
    if len(roots) != 1 or sp.simplify(roots[0] - chosen) != 0:
        raise ArithmeticError(f"inverse of the hysteretic force model: got {roots}")
    return roots[0], chosen
