"""Shared SIL helpers: build the checked-in generated C once per session and bind it."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np

from pamgen.cbuild import GeneratedController, build_generated
from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams, flatten
from pamgen.model.reference import ReferenceController

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / "generated"
BUILD = ROOT / "build" / "sil"
PARAMS_FILE = ROOT / "params" / "reference_rig.toml"
PRECISIONS = ("double", "float")


@cache
def reference_params() -> RigParams:
    return load_params(PARAMS_FILE)


@cache
def reference_controller() -> ReferenceController:
    return ReferenceController(reference_params())


@cache
def c_controller(precision: str) -> GeneratedController:
    return build_generated(GENERATED, BUILD, precision)


def prm_vector() -> np.ndarray:
    return np.asarray(flatten(reference_params()), float)


#: float unit roundoff
EPS_F = float(np.finfo(np.float32).eps) / 2
#: double comparison: relative 1e-12, with an absolute floor of 1e-12 x the output's scale over
#: the sample (sums of large terms cancel: relative error is meaningless near zero)
REL_D = 1e-12


def scale_of(values: np.ndarray) -> np.ndarray:
    """Per-column scale: the largest magnitude of each output over the sample set."""
    v = np.abs(np.asarray(values, float))
    return np.maximum(v.max(axis=0), 1e-300)


def assert_double_close(c: np.ndarray, ref: np.ndarray, names: list[str]) -> None:
    c, ref = np.atleast_2d(c), np.atleast_2d(ref)
    tol = REL_D * np.abs(ref) + REL_D * scale_of(ref)
    bad = np.abs(c - ref) > tol
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise AssertionError(
            f"{names[j]}: C {c[i, j]!r} vs Python {ref[i, j]!r} at point {i} "
            f"(tol {tol[i, j]:.3g}); {bad.sum()} of {bad.size} outside"
        )


def float_tolerance(ref: np.ndarray, perturbed: np.ndarray) -> np.ndarray:
    """Derived per-point float tolerance (docs/verification.md).

    ``perturbed`` is the double evaluation at inputs rounded to float: its distance to ``ref``
    is the error the float build makes before any arithmetic.  A float evaluation adds rounding
    in each operation; bound it by 8x the input-rounding effect plus 64 unit roundoffs of the
    output's scale (64 = the longest dependency chain of a kernel is ~60 sums of terms of the
    output's size, each with one rounding of EPS_F).
    """
    return 8.0 * np.abs(ref - perturbed) + 64.0 * EPS_F * scale_of(ref)


def assert_float_close(c: np.ndarray, ref: np.ndarray, tol: np.ndarray, names: list[str]) -> float:
    c, ref, tol = np.atleast_2d(c), np.atleast_2d(ref), np.atleast_2d(tol)
    err = np.abs(c - ref)
    bad = err > tol
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise AssertionError(
            f"{names[j]}: C(float) {c[i, j]!r} vs Python {ref[i, j]!r} at "
            f"point {i} (tol {tol[i, j]:.3g}); {bad.sum()} outside"
        )
    return float(np.max(err / np.maximum(tol, 1e-300)))


@cache
def recorded_trajectory():
    from pamgen.verify.trajectory import record

    return record(ReferenceController(reference_params()), reference_params())


@cache
def float_perturbed_replay():
    """Python reference replayed with every input rounded to float (see float_tolerance)."""
    from pamgen.verify.trajectory import replay

    rc = ReferenceController(reference_params())
    return replay(
        rc,
        recorded_trajectory(),
        prm=rc.prm,
        gains=rc.gains,
        cast=lambda a: np.asarray(a, np.float32).astype(float),
    )


def float_trajectory_tolerance(ref: np.ndarray, perturbed: np.ndarray) -> np.ndarray:
    """Derived per-output float tolerance for whole trajectories (docs/verification.md).

    Along a trajectory the state carries the rounding of earlier samples, and the most
    sensitive path (position -> tracking error -> velocity estimate -> observer -> valve
    command inside the dead-zone bridge) starts at an input.  So the float error is of the
    order of the largest effect of input rounding over the run, and the arithmetic roundings on
    that path add errors of the same size: 4x the largest input-rounding effect of each output,
    plus 64 unit roundoffs of its scale.
    """
    ref, perturbed = np.atleast_2d(ref), np.atleast_2d(perturbed)
    per_col = 4.0 * np.max(np.abs(ref - perturbed), axis=0) + 64.0 * EPS_F * scale_of(ref)
    return np.broadcast_to(per_col, ref.shape)
