"""Seeded planner inputs over the planner's documented input domain (measurement and tests).

``pam_traj_replan(now, z1, v_max, a_max, j_max)`` accepts positions, velocities and
accelerations with ``|x| <= FINITE_LIMIT`` and limits in ``LIMIT_RANGE``
(:mod:`pamgen.model.trajectory`, docs/trajectory.md "Validity").  Its cost on the target and its
float behaviour are measured over these classes of inputs (rows ``[z0, v0, a0, z1, v_max,
a_max, j_max]``; the reference sample's jerk is not an input of the plan):

``uniform``
    every input uniform over its documented range;
``log``
    the states uniform, the limits uniform in their logarithm (every decade as often);
``rig``
    moves of a rig: positions in [-1, 1] m (a fifth shorter than 1 mm), limits over the
    decades around the reference rig's, half of them from moving states up to 1.5 times the
    limits (so that about half of those are braked first);
``corners``
    every combination of the states at ``-FINITE_LIMIT``, 0 and ``FINITE_LIMIT`` and the limits
    at both ends of their range.

Used by the target report (``pamgen.firmware_c.tools.target_plan``) and the planner's tests.
"""

from __future__ import annotations

import itertools

import numpy as np

from pamgen.model.trajectory import FINITE_LIMIT, LIMIT_RANGE

#: the classes of :func:`domain_cases`, in the order of its rows
CLASSES = ("uniform", "log", "rig", "corners")
#: default number of rows of each drawn class (the corners are all 648 combinations)
DEFAULT_COUNTS = {"uniform": 8000, "log": 8000, "rig": 4000}


def corner_cases() -> np.ndarray:
    """The 648 corners: states in ``{-F, 0, F}``, limits at both ends of ``LIMIT_RANGE``."""
    f = FINITE_LIMIT
    rows = itertools.product([-f, 0.0, f], [-f, 0.0, f], [-f, 0.0, f], [-f, 0.0, f],
                             LIMIT_RANGE, LIMIT_RANGE, LIMIT_RANGE)  # fmt: skip
    return np.array([[z0, v0, a0, z1, vm, am, jm] for z0, v0, a0, z1, vm, am, jm in rows])


def rig_moves(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    """Start, target and limits of rig-sized moves: ``(z0, z1, v_max, a_max, j_max)``.

    Positions in [-1, 1] m, a fifth of the moves short (|D| < 1 mm, neither v nor a reached),
    limits log-uniform over v in [0.1, 3.2] m/s, a in [0.1, 10] m/s^2, j in [0.32, 100] m/s^3.
    """
    z0, z1 = rng.uniform(-1.0, 1.0, n), rng.uniform(-1.0, 1.0, n)
    short = rng.random(n) < 0.2
    z1[short] = z0[short] + rng.uniform(-1e-3, 1e-3, short.sum())
    vm, am, jm = (
        10 ** rng.uniform(-1, 0.5, n),
        10 ** rng.uniform(-1, 1, n),
        10 ** rng.uniform(-0.5, 2, n),
    )
    return z0, z1, vm, am, jm


def rig_cases(rng: np.random.Generator, n: int) -> np.ndarray:
    """Moves of a rig (see the module docstring): half from rest, half from moving states."""
    z0, z1, vm, am, jm = rig_moves(rng, n)
    moving = rng.random(n) < 0.5
    v0 = np.where(moving, vm * rng.uniform(-1.5, 1.5, n), 0.0)
    a0 = np.where(moving, am * rng.uniform(-1.5, 1.5, n), 0.0)
    return np.column_stack([z0, v0, a0, z1, vm, am, jm])


def domain_cases(seed: int, counts: dict[str, int] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Planner inputs of every class (:data:`CLASSES`), seeded.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng``.
    counts : dict, optional
        Rows per drawn class (default :data:`DEFAULT_COUNTS`); the corners are always all of
        them.

    Returns
    -------
    rows : numpy.ndarray
        Shape (n, 7): ``z0, v0, a0, z1, v_max, a_max, j_max``.
    labels : numpy.ndarray
        The class of each row (strings of :data:`CLASSES`).
    """
    counts = {**DEFAULT_COUNTS, **(counts or {})}
    rng = np.random.default_rng(seed)
    f, (lo, hi) = FINITE_LIMIT, LIMIT_RANGE
    n = counts["uniform"]
    uniform = np.column_stack([rng.uniform(-f, f, (n, 4)), rng.uniform(lo, hi, (n, 3))])
    n = counts["log"]
    log = np.column_stack(
        [rng.uniform(-f, f, (n, 4)), 10 ** rng.uniform(np.log10(lo), np.log10(hi), (n, 3))]
    )
    parts = {"uniform": uniform, "log": log, "rig": rig_cases(rng, counts["rig"]),
             "corners": corner_cases()}  # fmt: skip
    rows = np.vstack([parts[c] for c in CLASSES])
    labels = np.concatenate([np.full(len(parts[c]), c) for c in CLASSES])
    return rows, labels
