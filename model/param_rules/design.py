"""The outer loop's design model and gains in closed form (numpy), for the parameter rules.

The loader must not pull in the SymPy design (:mod:`pamgen.model.outer_loop`), so the rules that
need the gains compute them here the same way: the design model of eq. (25) (inner force loop
as the first-order lag of eq. (22), gravity and the Coulomb friction compensated),

    x = [F_m, z, z'],  x' = A x + B u,  A = [[-Kp, 0, 0], [0, 0, 1], [1/m, 0, -f_v/m]],
    B = [Kp, 0, 0]^T,

K by coefficient matching of det(sI - A + B K) (affine in K), and the observer gains of
eq. (33) as derived (H2 = m O1 O2 / Kp, H4 = -m (Kp + O1 + O2); docs/misprints.md).  Also the
matrix exponential of these small matrices (scaling and squaring of a Taylor series).
"""

from __future__ import annotations

import math

import numpy as np

#: Taylor terms of the scaled matrix exponential (||M|| <= 1/2: error below 1e-17)
_TAYLOR_TERMS = 18


def design_matrices(m: float, fv: float, kp: float) -> tuple[np.ndarray, np.ndarray]:
    """``A`` (3x3) and ``B`` (3x1) of the outer loop's design model.

    Parameters
    ----------
    m, fv, kp : float
        Mass (kg), viscous friction (N s/m), force-loop gain (1/s).

    Returns
    -------
    tuple of numpy.ndarray
        ``(A, B)``.
    """
    a = np.array([[-kp, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0 / m, 0.0, -fv / m]])
    b = np.array([[kp], [0.0], [0.0]])
    return a, b


def state_feedback(m: float, fv: float, kp: float, poles: tuple[float, ...]) -> np.ndarray:
    """``K`` (3 values) placing the eigenvalues of ``A - B K`` at ``poles``.

    Parameters
    ----------
    m, fv, kp : float
        Mass, viscous friction, force-loop gain.
    poles : tuple of float
        The tracking poles, 1/s.

    Returns
    -------
    numpy.ndarray
        ``[K1, K2, K3]``.

    Raises
    ------
    numpy.linalg.LinAlgError
        If the design model is not controllable (it is for m, Kp > 0).
    """
    a, b = design_matrices(m, fv, kp)
    base = np.poly(a)
    cols = [np.poly(a - b @ np.eye(3)[[i]]) - base for i in range(3)]
    want = np.real(np.poly(np.array(poles, float)))
    return np.linalg.solve(np.array(cols).T[1:], (want - base)[1:])


def observer_gains(m: float, kp: float, o1: float, o2: float) -> tuple[float, float]:
    """``(H2, H4)`` of the disturbance observer, eq. (33) as derived."""
    return m * o1 * o2 / kp, -m * (kp + o1 + o2)


def expm(mat: np.ndarray) -> np.ndarray:
    """Matrix exponential of a small matrix (scaling and squaring of a Taylor series).

    Parameters
    ----------
    mat : numpy.ndarray
        Square matrix with finite entries.

    Returns
    -------
    numpy.ndarray
        ``exp(mat)``.
    """
    norm = float(np.max(np.sum(np.abs(mat), axis=1)))
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    scaled = mat / 2.0**squarings
    out = term = np.eye(mat.shape[0])
    for k in range(1, _TAYLOR_TERMS):
        term = term @ scaled / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out
