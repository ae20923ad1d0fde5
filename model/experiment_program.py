"""The experiment program: a schedule unrolled into the steps the generated sequencer runs.

The order is fixed, stated here and in docs/experiments.md, and the sequencer runs the steps in
it, never skipping one (a resume starts at the first step of an experiment):

1. **valve** (closed vessel): the operator connects the vessel; for each filling voltage
   (inside the dead zone first) vent the vessel, settle, log a run; for each emptying voltage
   charge it from the supply, settle, log a run; vent; the operator reconnects the muscle.
   First, because it needs no load and no controller, and the volume experiment uses its
   vessel runs as the reference flow.
2. **volume** (clamped muscle): for each position the operator clamps the trolley; vent,
   settle and log a fill at ``volume.voltage_V``, ``fills_per_position`` times; then unclamp.
3. **area** (slow ramps): for each load the operator sets it; an up ramp (creep out of the
   dead zone, then the found edge plus ``opening_V``) and a down ramp are logged; vent.
4. **friction** (constant-velocity moves): for each load the operator sets it; an unlogged
   up ramp lifts the trolley into the range; the controller generated from the current
   parameter file (``pamgen generate``; its gains recomputed for the load) takes over, holds,
   and moves up and down once at every speed, each move a logged run; the controller lets go,
   an unlogged down ramp lowers the trolley, vent.

Each :class:`Step` becomes one initializer of ``<prefix>_exp_program`` (codegen), with its
description as a comment.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields

from pamgen.model import experiments as ex
from pamgen.model.experiment_file import EXPERIMENTS, Schedule
from pamgen.model.parameters import RigParams

#: step operations: name -> code (``<PREFIX>_EXP_OP_*``) and what it does
OPS: dict[str, tuple[int, str]] = {
    "end": (0, "the program is over: valve venting, result DONE"),
    "operator": (1, "ask the operator (ask, load_kg = its value) and wait, venting"),
    "vent": (2, "full exhaust until p <= p_end_Pa and the pressure has stopped falling"),
    "charge": (3, "full supply until p >= p_end_Pa or the pressure stops rising near supply"),
    "settle": (4, "the safe voltage for min_ticks"),
    "run": (5, "u_V for at least min_ticks, until p passes p_end_Pa or max_ticks (logged)"),
    "ramp": (
        6,
        "creep from u0 until the valve flows, then the edge + u_V, until z_end_m or p_end_Pa",
    ),
    "control": (7, "the generated controller with load_kg, handed over at the measured state"),
    "move": (8, "closed-loop move to z_end_m at speed_m_per_s, pre_s before, post_s after"),
    "release": (9, "the controller lets go: safe voltage"),
}
#: operator steps: name -> code (``<PREFIX>_EXP_ASK_*``)
ASKS: dict[str, int] = {
    "none": 0,
    "connect_vessel": 1,
    "connect_muscle": 2,
    "clamp": 3,
    "unclamp": 4,
    "set_load": 5,
}
#: time-outs of the preparing steps, s
VENT_TIMEOUT_S, CHARGE_TIMEOUT_S = 60.0, 60.0
#: lift the trolley this far below the moves' lower end before the hand-over, m
LIFT_BELOW_M = 0.005
#: speed of the first move after the hand-over (to the moves' lower end), m/s
APPROACH_SPEED_M_PER_S = 0.02


@dataclass(frozen=True)
class Step:
    """One program step (the fields of ``<prefix>_exp_step_t``; unused ones are 0).

    Attributes
    ----------
    op, experiment, ask : str
        Operation (:data:`OPS`), experiment (:data:`EXPERIMENTS`), operator step (:data:`ASKS`).
    direction : int
        +1 filling / up, -1 emptying / down, 0 none.
    run : int
        Run number within its experiment (logged steps), else 0.
    log_every : int
        Log every n-th sample (0: not logged).
    min_ticks, max_ticks : int
        Shortest duration; time-out (0: none), samples.
    u_V : float
        The run's voltage; for ramps the opening beyond the found edge, V.
    load_kg, vessel_m3, z_end_m, p_end_Pa : float
        Load (or an operator step's value); vessel volume; end position; end pressure.
    speed_m_per_s, accel_m_per_s2, jerk_m_per_s3, pre_s, post_s : float
        The move's planner limits and logged margins.
    note : str
        What the step does (the C comment).
    """

    op: str
    experiment: str
    note: str
    ask: str = "none"
    direction: int = 0
    run: int = 0
    log_every: int = 0
    min_ticks: int = 0
    max_ticks: int = 0
    u_V: float = 0.0
    load_kg: float = 0.0
    vessel_m3: float = 0.0
    z_end_m: float = 0.0
    p_end_Pa: float = 0.0
    speed_m_per_s: float = 0.0
    accel_m_per_s2: float = 0.0
    jerk_m_per_s3: float = 0.0
    pre_s: float = 0.0
    post_s: float = 0.0


#: the C field order of ``<prefix>_exp_step_t``
STEP_FIELDS = tuple(f.name for f in fields(Step) if f.name != "note")


def build_program(s: Schedule, params: RigParams) -> list[Step]:
    """Unroll a schedule into its steps, in the fixed order (module docstring).

    Parameters
    ----------
    s : Schedule
        The validated schedule.
    params : RigParams
        The rig (ambient and supply pressure, the loop rate).

    Returns
    -------
    list of Step
        Ending with one ``end`` step.
    """
    g, ts = params.gas, params.controller.sample_period_s

    def ticks(t: float) -> int:
        return int(round(t / ts))

    def every(table: str) -> int:
        return int(round(1.0 / (s[table]["log_rate_Hz"] * ts)))

    lim = s["limits"]
    vent_to = g.ambient_pressure_Pa + lim["vent_margin_Pa"]
    prog: list[Step] = []

    def vent(exp: str, why: str) -> None:
        prog.append(
            Step("vent", exp, f"vent {why}", p_end_Pa=vent_to, max_ticks=ticks(VENT_TIMEOUT_S))
        )

    def ask(exp: str, what: str, value: float = 0.0, note: str = "") -> None:
        prog.append(Step("operator", exp, note or f"operator: {what}", ask=what, load_kg=value))

    if s["valve"]["enabled"]:
        va = s["valve"]
        vol = va["vessel_volume_m3"]
        ask("valve", "connect_vessel", vol, f"operator: connect the {vol * 1e3:g} L vessel")
        runs = (
            [(u, 1) for u in sorted(va["inside_voltages_V"])]
            + [(u, 1) for u in sorted(va["fill_voltages_V"])]
            + [(u, -1) for u in sorted(va["vent_voltages_V"], reverse=True)]
        )
        for k, (u, d) in enumerate(runs, start=1):
            if d > 0:
                vent("valve", "the vessel")
            else:
                prog.append(
                    Step(
                        "charge",
                        "valve",
                        "charge the vessel from the supply",
                        p_end_Pa=0.97 * g.supply_pressure_Pa,
                        max_ticks=ticks(CHARGE_TIMEOUT_S),
                    )
                )
            prog.append(Step("settle", "valve", "settle", min_ticks=max(1, ticks(va["settle_s"]))))
            prog.append(
                Step(
                    "run",
                    "valve",
                    f"valve run {k}: {'fill' if d > 0 else 'empty'} at {u:g} V",
                    direction=d,
                    run=k,
                    log_every=every("valve"),
                    u_V=u,
                    vessel_m3=vol,
                    min_ticks=ticks(va["min_run_time_s"]),
                    max_ticks=ticks(va["run_time_s"]),
                    p_end_Pa=0.98 * g.supply_pressure_Pa if d > 0 else 1.03 * g.ambient_pressure_Pa,
                )
            )
        vent("valve", "the vessel")
        ask("valve", "connect_muscle")
    if s["volume"]["enabled"]:
        vo = s["volume"]
        k = 0
        for z in vo["positions_m"]:
            ask("volume", "clamp", z, f"operator: clamp the trolley at {z:g} m")
            for _ in range(vo["fills_per_position"]):
                k += 1
                vent("volume", "the clamped muscle")
                prog.append(Step("settle", "volume", "settle", min_ticks=ticks(0.5)))
                prog.append(
                    Step(
                        "run",
                        "volume",
                        f"volume run {k}: fill at {vo['voltage_V']:g} V",
                        direction=1,
                        run=k,
                        log_every=every("volume"),
                        u_V=vo["voltage_V"],
                        max_ticks=ticks(vo["run_time_s"]),
                        p_end_Pa=vo["pressure_max_Pa"],
                        z_end_m=z,
                    )
                )
        vent("volume", "the clamped muscle")
        ask("volume", "unclamp")
    if s["area"]["enabled"]:
        ar = s["area"]
        for k, m in enumerate(ar["loads_kg"]):
            ask("area", "set_load", m, f"operator: set the load to {m:g} kg")
            for d, n in ((1, 2 * k + 1), (-1, 2 * k + 2)):
                prog.append(
                    Step(
                        "ramp",
                        "area",
                        f"area run {n}: ramp {'up' if d > 0 else 'down'} at {m:g} kg",
                        direction=d,
                        run=n,
                        log_every=every("area"),
                        u_V=ar["opening_V"],
                        load_kg=m,
                        max_ticks=ticks(ar["run_time_s"]),
                        z_end_m=ar["z_top_m"] if d > 0 else ar["z_bottom_m"],
                        p_end_Pa=ar["pressure_top_Pa"] if d > 0 else vent_to,
                    )
                )
            vent("area", "the muscle (trolley on its stop)")
    if s["friction"]["enabled"]:
        _friction(prog, s, params, ticks, every("friction"), vent)
    prog.append(Step("end", "friction", "end of the program"))
    return prog


def _friction(
    prog: list[Step],
    s: Schedule,
    params: RigParams,
    ticks: Callable[[float], int],
    every: int,
    vent: Callable[[str, str], None],
) -> None:
    """The friction experiment's steps (see the module docstring)."""
    fr, ar = s["friction"], s["area"]
    opening = ar["opening_V"]
    k = 0
    for m in fr["loads_kg"]:
        prog.append(
            Step(
                "operator",
                "friction",
                f"operator: set the load to {m:g} kg",
                ask="set_load",
                load_kg=m,
            )
        )
        t_lift = ex.ramp_time(params, m, opening, fr["z_low_m"], ar["pressure_top_Pa"])
        prog.append(
            Step(
                "ramp",
                "friction",
                f"lift {m:g} kg into the range",
                direction=1,
                u_V=opening,
                load_kg=m,
                z_end_m=fr["z_low_m"] - LIFT_BELOW_M,
                p_end_Pa=ar["pressure_top_Pa"],
                max_ticks=ticks(
                    min(max(3.0 * t_lift + 20.0, 60.0), 600.0) if math.isfinite(t_lift) else 600.0
                ),
            )
        )
        prog.append(
            Step("control", "friction", f"hand over to the controller at {m:g} kg", load_kg=m)
        )
        prog.append(
            Step(
                "move",
                "friction",
                f"approach {fr['z_low_m']:g} m and hold",
                z_end_m=fr["z_low_m"],
                speed_m_per_s=APPROACH_SPEED_M_PER_S,
                accel_m_per_s2=fr["accel_m_per_s2"],
                jerk_m_per_s3=fr["jerk_m_per_s3"],
                post_s=fr["settle_s"],
                load_kg=m,
            )
        )
        for v in fr["speeds_m_per_s"]:
            for z_end in (fr["z_high_m"], fr["z_low_m"]):
                k += 1
                up = z_end > fr["z_low_m"]
                prog.append(
                    Step(
                        "move",
                        "friction",
                        f"friction run {k}: {'up' if up else 'down'} at {v:g} m/s, {m:g} kg",
                        direction=1 if up else -1,
                        run=k,
                        log_every=every,
                        load_kg=m,
                        z_end_m=z_end,
                        speed_m_per_s=v,
                        accel_m_per_s2=fr["accel_m_per_s2"],
                        jerk_m_per_s3=fr["jerk_m_per_s3"],
                        pre_s=fr["pre_s"],
                        post_s=fr["post_s"],
                    )
                )
        prog.append(Step("release", "friction", "the controller lets go"))
        prog.append(
            Step(
                "ramp",
                "friction",
                f"lower {m:g} kg onto the stop",
                direction=-1,
                u_V=opening,
                load_kg=m,
                z_end_m=ar["z_bottom_m"],
                p_end_Pa=params.gas.ambient_pressure_Pa + s["limits"]["vent_margin_Pa"],
                max_ticks=ticks(ar["run_time_s"]),
            )
        )
        vent("friction", "the muscle (trolley on its stop)")


def experiment_code(name: str) -> int:
    """``<PREFIX>_EXP_<NAME>``: the index of an experiment in :data:`EXPERIMENTS`."""
    return EXPERIMENTS.index(name)
