"""Points where a float build leaves its tolerance exactly as the symbolic graph does in float.

A decision within float rounding of its threshold (a pressure residual at its gate, a CUSUM at
its limit, the governor tracker's time-optimal filter at a switch) can come out either way in
the float build, from the rounding of the operations before it rather than of the inputs, and
an output that is discontinuous there jumps with it.  :func:`float_rounding_flips` evaluates the
kernel's SX graph operation by operation in float32 (:func:`pamgen.model.float_build.evaluate`,
with the C math library's transcendentals) at the points where the C float differs from the
double reference beyond the tolerance, or in its status: where that evaluation gives the C's
status and, within the tolerance, its values, the point is float rounding, not a fault of the
printed code.  The checks (:mod:`pamgen.verify.kernels`, :mod:`pamgen.verify.governor_sil`)
leave such points out and count them against the same bound as the input-rounding flips.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from pamgen.model.float_build import evaluate


def float_rounding_flips(
    fn: Any,
    consts: Sequence[np.ndarray],
    rows: Sequence[np.ndarray],
    compared: tuple[np.ndarray, np.ndarray, np.ndarray],
    candidates: np.ndarray,
    outputs: Sequence[int],
) -> np.ndarray:
    """Points whose C float values and status are the graph's own, evaluated in float32.

    Parameters
    ----------
    fn : casadi.Function
        The kernel's SX function.
    consts : sequence of numpy.ndarray
        Its leading inputs that are the same for every point (parameters, gains).
    rows : sequence of numpy.ndarray
        Its further inputs, one row per point.
    compared : tuple of numpy.ndarray
        ``(got, want, tol)``: the C's and the double reference's columns, ``(n, m)``, the
        status last and non-finite values as 0, and the values' tolerance, ``(n, m - 1)``.
    candidates : numpy.ndarray
        Points to consider (bool per point): those whose decisions input rounding leaves alone.
    outputs : sequence of int
        The outputs of ``fn`` whose entries, in this order, are the ``m`` columns.

    Returns
    -------
    numpy.ndarray
        Bool per point: off the tolerance or in its status, and reproduced by the float graph.
    """
    got, want, tol = compared
    off = np.any(np.abs(got[:, :-1] - want[:, :-1]) > tol, axis=1) | (got[:, -1] != want[:, -1])
    idx = np.nonzero(candidates & off)[0]
    out = np.zeros(len(got), bool)
    if idx.size:
        args = [np.asarray(c, float) for c in consts] + [r[idx].T for r in rows]
        ev = evaluate(fn, args, np.float32)
        f = np.column_stack([ev[k].T for k in outputs]).astype(float)
        f = np.where(np.isfinite(f), f, 0.0)
        close = np.all(np.abs(got[idx, :-1] - f[:, :-1]) <= tol[idx], axis=1)
        out[idx] = close & (got[idx, -1] == f[:, -1])
    return out
