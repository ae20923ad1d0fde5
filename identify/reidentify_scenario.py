"""The two-file scenario of re-identification: truth and controller from different files.

:func:`two_rig_scenario` simulates the rig of one parameter file under a controller generated
from another; the fig5 check (:mod:`pamgen.identify.reidentify_checks`) and
``tools/make_example_data.py`` use it.  :mod:`pamgen.identify.reidentify` re-exports it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams
from pamgen.sim.scenario import Scenario, load_scenario


@dataclass(frozen=True)
class TwoRigScenario(Scenario):
    """A scenario whose controller is generated from another parameter file than the truth's.

    ``params_path`` is the simulated (true) rig, ``controller_path`` the controller's model;
    the mismatch factors are not applied.
    """

    controller_path: Path = Path()

    def controller_params(self) -> RigParams:
        """The controller's model: the parameters of ``controller_path``."""
        return load_params(self.controller_path)


def two_rig_scenario(
    template: str | Path | Scenario,
    truth_path: str | Path,
    controller_path: str | Path,
    **changes: Any,
) -> TwoRigScenario:
    """A scenario with the truth and the controller from two parameter files.

    Parameters
    ----------
    template : str, Path or Scenario
        Scenario to copy (name such as ``"fig5"``, file, or loaded scenario).
    truth_path : str or Path
        Parameter file of the simulated rig.
    controller_path : str or Path
        Parameter file the controller is generated from.
    **changes
        Further fields to replace (e.g. ``move=...``, ``duration_s=...``, ``truth=...``).

    Returns
    -------
    TwoRigScenario
        The combined scenario.
    """
    sc = template if isinstance(template, Scenario) else load_scenario(template)
    fields = {f.name: getattr(sc, f.name) for f in dataclasses.fields(Scenario)}
    fields.update(params_path=Path(truth_path).resolve(), mismatch=dict.fromkeys(sc.mismatch, 1.0))
    fields.update(changes)
    return TwoRigScenario(**fields, controller_path=Path(controller_path).resolve())


#: the friction moves' settle times before and after the planned move, and their limits
#: (acceleration m/s^2, jerk m/s^3; the speed is the move's)
FRICTION_PRE_S, FRICTION_POST_S = 0.3, 0.4
FRICTION_ACCEL, FRICTION_JERK = 0.5, 5.0


def friction_move_scenario(
    truth_path: str | Path,
    controller_path: str | Path,
    run: int,
    z0: float,
    z1: float,
    speed: float,
    **changes: Any,
) -> TwoRigScenario:
    """fig5 as one constant-velocity friction move ``z0 -> z1`` at ``speed`` (m/s), number ``run``.

    The move is planned with :data:`FRICTION_ACCEL` and :data:`FRICTION_JERK` and starts after
    :data:`FRICTION_PRE_S`; the run ends :data:`FRICTION_POST_S` after it.  ``changes`` go to
    :func:`two_rig_scenario` (e.g. the truth's seed).
    """
    # deferred: importing it at the top would load CasADi with this module
    from pamgen.model.trajectory import KinematicLimits, plan_field, plan_move

    plan = plan_move(z0, z1, KinematicLimits(speed, FRICTION_ACCEL, FRICTION_JERK))
    dur = FRICTION_PRE_S + plan_field(plan, "T_total") + FRICTION_POST_S
    return two_rig_scenario(
        "fig5",
        truth_path,
        controller_path,
        name=f"friction{run}",
        duration_s=round(dur, 3),
        move={
            "z0_m": z0,
            "z1_m": z1,
            "t_start_s": FRICTION_PRE_S,
            "v_max_m_per_s": speed,
            "a_max_m_per_s2": FRICTION_ACCEL,
            "j_max_m_per_s3": FRICTION_JERK,
        },
        **changes,
    )
