"""Cheaper exact-enough forms of library functions for the controller kernels.

``tanhf`` costs about 90 instructions per call on the Cortex-M4F (newlib: ``expm1f`` inside,
a branch per range); the controller needs ``tanh`` only for the Coulomb compensation
``f_c tanh(zdot_d / eps_c)`` (eq. 9 inverted), where an error of 1e-7 relative is 1 uN.

:func:`tanh_rational` is the minimax rational approximation of degree (9, 8):

    tanh(x) ~ r(x) = x P(x^2) / Q(x^2),   |x| <= TANH_CLAMP = 9,   r(+-x) = r(+-9) beyond,

with P, Q of degree 4 in ``x^2`` (:data:`TANH_P`, :data:`TANH_Q`, fitted by
``tools/fit_tanh.py``: Lawson-weighted linearised least squares on the relative error).
Stated accuracy (``tests/model/test_fastmath.py`` checks both on 2 million points and the limits):

* in double precision ``|r(x) - tanh(x)| <= TANH_REL_ERROR |tanh(x)|`` for every real x
  (the fit's equi-oscillation 2.06e-8, including ``1 - tanh(9) = 3.0e-8`` beyond the clamp,
  which r matches to 2e-8);
* evaluated in single precision (the M4F build) the rounding of 9 multiply-adds and one
  division adds at most :data:`TANH_FLOAT_EXTRA` (a few float ulps).

Q has no zero on [0, 81] (it increases from 1).  A NaN argument gives ``r(-9)``, not NaN, as
the compare-and-select clamp returns its bound (the controller masks every output of a
non-finite reference with its fault flag).  Cost on the M4F: two compare-selects, 9 FMA-class
operations and one VDIV, and none of them at zero: ``r(0) = 0`` is taken without them (a
reference at rest, the usual sample of a positioning move, needs no compensation slope).
"""

from __future__ import annotations

from typing import Any

import casadi as ca

#: |x| beyond which r is held at r(+-TANH_CLAMP) (1 - tanh(9) = 3.0e-8)
TANH_CLAMP = 9.0
#: coefficients of P(s) and Q(s), s = x^2, ascending (tools/fit_tanh.py)
TANH_P: tuple[float, ...] = (
    9.9999997944508390e-01,
    1.3381020475075295e-01,
    3.4955816606216262e-03,
    2.0608964714819832e-05,
    1.3354484740268902e-08,
)
TANH_Q: tuple[float, ...] = (
    1.0,
    4.6714336075339835e-01,
    2.5876958452556015e-02,
    3.2856237201159657e-04,
    7.7764884497816267e-07,
)
#: relative error bound of r in double precision, over all real x
TANH_REL_ERROR = 2.1e-8
#: further relative error of a single-precision evaluation
TANH_FLOAT_EXTRA = 4.0e-7


def _horner(coeffs: tuple[float, ...], s: Any) -> Any:
    acc: Any = coeffs[-1]
    for c in reversed(coeffs[:-1]):
        acc = acc * s + c
    return acc


def tanh_rational(x: Any) -> Any:
    """Rational approximation of tanh (module docstring: form, accuracy, cost).

    Parameters
    ----------
    x : casadi.SX or float
        Argument.

    Returns
    -------
    casadi.SX
        ``r(x)``, within TANH_REL_ERROR of ``tanh(x)`` (relative).
    """
    xc = ca.fmin(ca.fmax(x, -TANH_CLAMP), TANH_CLAMP)
    s = xc * xc
    r = xc * _horner(TANH_P, s) / _horner(TANH_Q, s)
    # the same values, the rational only off zero: at zero (of either sign) it is 0, and a
    # reference at rest needs none of its work (the printer guards it by the condition,
    # pamgen.codegen.printer_regions)
    return ca.if_else(x != 0.0, r, 0.0)
