"""The C math library's transcendental functions, element by element, in double and in float.

The generated C calls ``exp``/``expf``, ``log``/``logf``, ``pow``/``powf``, ... of the
platform's C library, and CasADi's own evaluation calls the same ``std::exp`` in double.
numpy's ufuncs do not: on a CPU with AVX-512 (or AVX2) numpy evaluates ``np.exp``, ``np.log``,
``np.power``, ``np.tanh``, ... with its own vectorised kernels, which may round differently
in the last bit, so an interpreter built on them matches CasADi or the C float build on one
machine and not on the next.  :func:`libm_unary` and :func:`libm_binary` call the C library
through :mod:`ctypes` instead, one element at a time (the graphs evaluated this way have a few
dozen transcendental operations).  Correctly rounded operations (``+ - * /``, ``sqrt``,
``fabs``, ``floor``, ``fmin``, ...) stay numpy's: they are the same everywhere.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from collections.abc import Callable
from functools import cache

import numpy as np

Unary = Callable[[np.ndarray], np.ndarray]
Binary = Callable[[np.ndarray, np.ndarray], np.ndarray]


class MathLibraryError(RuntimeError):
    """The C math library (or one of its functions) cannot be loaded."""


@cache
def _library() -> ctypes.CDLL:
    name = ctypes.util.find_library("m") or ctypes.util.find_library("c")
    if name is None:
        raise MathLibraryError("no C math library found (ctypes.util.find_library('m'))")
    return ctypes.CDLL(name)


@cache
def _function(name: str, single: bool, nargs: int) -> Callable[..., float]:
    """``name`` (double) or ``name + 'f'`` (float) of the C math library, typed."""
    cname = name + ("f" if single else "")
    ctype = ctypes.c_float if single else ctypes.c_double
    try:
        fn = getattr(_library(), cname)
    except AttributeError as exc:
        raise MathLibraryError(f"the C math library has no {cname}") from exc
    fn.restype = ctype
    fn.argtypes = [ctype] * nargs
    return fn


def libm_unary(name: str) -> Unary:
    """``x -> name(x)`` of the C math library, in the precision of ``x`` (float32 or float64)."""

    def call(x: np.ndarray) -> np.ndarray:
        x = np.asarray(x)
        fn = _function(name, x.dtype == np.float32, 1)
        return np.array([fn(float(v)) for v in x.ravel()], x.dtype).reshape(x.shape)

    return call


def libm_binary(name: str) -> Binary:
    """``(a, b) -> name(a, b)`` of the C math library, in the precision of ``a``."""

    def call(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        a, b = np.broadcast_arrays(np.asarray(a), np.asarray(b))
        fn = _function(name, a.dtype == np.float32, 2)
        out = [fn(float(u), float(v)) for u, v in zip(a.ravel(), b.ravel(), strict=True)]
        return np.array(out, a.dtype).reshape(a.shape)

    return call
