"""Shared fixtures: the reference rig, a cached gain evaluator and seeded random parameter sets.

The random sets are drawn with explicit seeds (``numpy.random.default_rng``) from the reference
rig by changing the design quantities the derivations depend on: mass, viscous friction, Kp,
the tracking and observer poles (distinct, repeated and nearly repeated) and the sample period.
Every set is checked against the physical rules of :mod:`pamgen.model.param_checks` so that only
valid
sets are used.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pamgen.model.gains import gains_function, split_gains
from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams, flatten

REPO = Path(__file__).resolve().parents[1]
REFERENCE_TOML = REPO / "params" / "reference_rig.toml"


@dataclass(frozen=True)
class DrawSpec:
    """How one random parameter set is drawn: seed and pole patterns."""

    seed: int
    tracking: str = "distinct"  # "distinct" | "repeated" (P0 = P1 = P2)
    observer: str = "distinct"  # "distinct" | "repeated" (O1 = O2) | "nearly" (|O1-O2| ~ 1e-7)

    @property
    def id(self) -> str:
        return f"seed{self.seed}-P{self.tracking}-O{self.observer}"


#: the random sets used by the parametrised ``random_params`` fixture
DRAW_SPECS: tuple[DrawSpec, ...] = (
    DrawSpec(11),
    DrawSpec(12),
    DrawSpec(13),
    DrawSpec(14),
    DrawSpec(15, observer="repeated"),
    DrawSpec(16, observer="nearly"),
    DrawSpec(17, tracking="repeated"),
    DrawSpec(18, tracking="repeated", observer="repeated"),
)


def draw_params(base: RigParams, spec: DrawSpec) -> RigParams:
    """A random but valid parameter set derived from ``base``.

    Parameters
    ----------
    base : RigParams
        Reference parameter set (everything not drawn is kept).
    spec : DrawSpec
        Seed and pole patterns.

    Returns
    -------
    RigParams
        The drawn set; it passes :func:`pamgen.model.param_checks.physical_violations` without
        errors.
    """
    from pamgen.model.param_checks import physical_violations

    rng = np.random.default_rng(spec.seed)
    mass = rng.uniform(30.0, 90.0)  # the reference window holds at most 90.3 kg at z_max
    fv = rng.uniform(0.0, 150.0)
    Ts = rng.uniform(2.0e-4, 2.0e-3)
    Kp = rng.uniform(20.0, min(150.0, 0.2 / Ts))
    p_slow = rng.uniform(5.0, 40.0)
    if spec.tracking == "repeated":
        P = (-p_slow,) * 3
    else:
        r1, r2 = rng.uniform(1.25, 2.0, 2)
        P = (-p_slow, -p_slow * r1, -p_slow * r1 * r2)
    o_slow = -min(P) * rng.uniform(1.5, 3.0)
    if spec.observer == "repeated":
        Op = (-o_slow, -o_slow)
    elif spec.observer == "nearly":
        Op = (-o_slow, -o_slow * (1.0 + 1.0e-9))
    else:
        Op = (-o_slow, -o_slow * rng.uniform(1.2, 2.0))
    lam = -rng.uniform(100.0, 0.9 / Ts)
    params = base.replace(
        load__mass_kg=float(mass),
        load__viscous_friction_Ns_per_m=float(fv),
        controller__sample_period_s=float(Ts),
        controller__force_loop_gain_per_s=float(Kp),
        controller__tracking_poles_per_s=tuple(float(x) for x in P),
        controller__observer_poles_per_s=tuple(float(x) for x in Op),
        controller__velocity_observer_pole_per_s=float(lam),
    )
    errors, _ = physical_violations(params)
    assert not errors, f"drawn parameter set {spec.id} is invalid: {errors}"
    return params


@pytest.fixture(scope="session")
def ref_params() -> RigParams:
    """The bundled reference rig (params/reference_rig.toml)."""
    return load_params(REFERENCE_TOML)


@pytest.fixture(scope="session")
def gains_of():
    """Evaluate the derived gains of a parameter set: ``gains_of(params) -> {name: ndarray}``.

    The CasADi gain function is built once per session (building it from the SymPy design is
    the expensive part); ``obs_phi`` and ``obs_gamma`` are returned as 2x2 arrays.
    """
    fn = gains_function()

    def evaluate(params: RigParams) -> dict[str, np.ndarray]:
        flat = np.asarray(fn(flatten(params)), float).ravel()
        blocks = {k: np.asarray(v, float) for k, v in split_gains(flat).items()}
        blocks["obs_phi"] = blocks["obs_phi"].reshape(2, 2)
        blocks["obs_gamma"] = blocks["obs_gamma"].reshape(2, 2)
        return blocks

    return evaluate


@pytest.fixture(scope="session", params=DRAW_SPECS, ids=lambda s: s.id)
def random_params(request: pytest.FixtureRequest, ref_params: RigParams) -> RigParams:
    """One of the seeded random valid parameter sets of :data:`DRAW_SPECS`."""
    return draw_params(ref_params, request.param)


@pytest.fixture(scope="session")
def all_param_sets(ref_params: RigParams) -> list[RigParams]:
    """The reference rig followed by every random set of :data:`DRAW_SPECS`."""
    return [ref_params, *(draw_params(ref_params, s) for s in DRAW_SPECS)]
