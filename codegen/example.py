"""Content of the generated ``examples/main.c``: the demonstration run and the status reactions.

The template (``example_main.c.jinja``) holds the loop's structure; the numbers of the
demonstration (where the brake holds the trolley, where it moves) and what the loop does on
each status bit are here, so that a new status bit of
:data:`pamgen.model.signals.STATUS_BITS` needs a decision (``tests/codegen/test_example_build.py``
checks that every bit has one).
"""

from __future__ import annotations

from dataclasses import dataclass

from pamgen.model.signals import FAULT_MASK, STATUS_BITS


@dataclass(frozen=True)
class Reaction:
    """What the example loop does when one status bit is set.

    Attributes
    ----------
    bit : str
        Name in :data:`pamgen.model.signals.STATUS_BITS`.
    advice : str
        What the bit means for an application and what it should do (a C comment).
    statement : str
        The example's C statement (``{p}`` is the prefix).
    """

    bit: str
    advice: str
    statement: str


REACTIONS: tuple[Reaction, ...] = (
    Reaction(
        "VALVE_SATURATED",
        "the command is at a valve voltage limit: the move asks for more flow than the valve "
        "gives. Nothing winds up (the observer sees what the valve delivers), but persistently "
        "it means the plan is outside the rig's envelope: check it with {p}_traj_check.",
        "++app->n_saturated;",
    ),
    Reaction(
        "PRESSURE_LIMITED",
        "the desired pressure was clipped to [pressure_min, pressure_max]: the load or the move "
        "needs a pressure outside the range. Persistently: lighter load or slower moves.",
        "++app->n_pressure_limited;",
    ),
    Reaction(
        "FAULT_MEAS_NONFINITE",
        "the encoder reading is NaN or infinite: this sample commanded the safe voltage (the "
        "muscle holds its air); the controller resumes by itself with the next sane sample. "
        "Count it; stop only when it lasts (a broken sensor).",
        "if (++app->n_sensor_faults > 100u) {{ app->phase = APP_STOPPED; }}",
    ),
    Reaction(
        "FAULT_MEAS_RANGE",
        "the position is no position of the rig (an encoder fault), or it left the operating "
        "range with the return disabled (range_return_speed 0: hold): safe voltage. Stop and "
        "decide; by default the controller returns into the range by itself (RANGE_RETURN).",
        "app->phase = APP_STOPPED;",
    ),
    Reaction(
        "FAULT_REF",
        "the reference is non-finite, outside the operating range or beyond the rig's "
        "kinematic bounds (a bad planner input): safe voltage for this sample. Plan a hold at "
        "the measured position instead.",
        "app_hold_here(app, meas);",
    ),
    Reaction(
        "STATE_RESET",
        "the controller state was non-finite (memory corruption) or not initialised, and the "
        "step re-initialised it from this sample, bumplessly: nothing to do; log it.",
        "++app->n_other;",
    ),
    Reaction(
        "Z_IMPLAUSIBLE",
        "the encoder sample missed its prediction by more than a healthy sample can (a spike, "
        "or a jump the rig cannot make): the controller used its prediction instead and keeps "
        "tracking. Log it; many in a row mean a faulty encoder or cable.",
        "++app->n_other;",
    ),
    Reaction(
        "P_IMPLAUSIBLE",
        "the pressure sample missed the model's prediction by more than the noise and the "
        "model's uncertainty explain: the controller used its prediction instead and keeps "
        "tracking; rejected for longer than supervision.pressure_bridge_s it is a P_FAULT.",
        "++app->n_other;",
    ),
    Reaction(
        "RANGE_RETURN",
        "the trolley is outside [z_min, z_max]: the controller does not track, it returns "
        "the trolley into the range at range_return_speed (vent above, fill below) and then "
        "tracks again. The reference should not ask for anything there meanwhile.",
        "++app->n_other;",
    ),
    Reaction(
        "P_FAULT",
        "the pressure reading is unusable (non-finite, outside its validity range) or does not "
        "follow the commanded flow (stuck, frozen, a gain change): the predicted pressure "
        "replaces it. A short fault is bridged; a persistent one latches and SAFE_STOP stops "
        "the load on the encoder. Log it; repair, then acknowledge ({p}_ctrl_ack).",
        "++app->n_sensor_faults;",
    ),
    Reaction(
        "Z_FAULT",
        "the encoder stayed frozen while the trolley moved: it latches and SAFE_STOP stops the "
        "load on the pressure loop and the model (dead reckoning). Log it; repair, then "
        "acknowledge ({p}_ctrl_ack).",
        "++app->n_sensor_faults;",
    ),
    Reaction(
        "Z_FROZEN",
        "the encoder repeated its reading while the trolley moved: the prediction bridges it "
        "(up to supervision.encoder_bridge_s, then Z_FAULT). Count it.",
        "++app->n_other;",
    ),
    Reaction(
        "SAFE_STOP",
        "the safe reaction to a sensor fault runs and the reference is ignored: stop the "
        "planner, tell the operator, and wait for the acknowledgement; after it re-plan from "
        "the measured position (app_acknowledge).",
        "app->phase = APP_SAFE;",
    ),
    Reaction(
        "BRAKE_REQUEST",
        "the controller asks for the holding brake (the hold at the safe voltage, or a "
        "controlled stop at rest): engage it if the rig has one.",
        "app->brake_request = 1;",
    ),
    Reaction(
        "REF_LIMITED",
        "the reference asks for more than the rig can do (pressure beyond the limits, more "
        "flow than the valve gives at this pressure, a jump, a position outside the range): "
        "the controller follows a governed reference that stays inside the envelope and "
        "rejoins the reference once it fits (never during SAFE_STOP, which ignores the "
        "reference). The loop keeps running; persistently, plan slower moves (check them with "
        "{p}_traj_check).",
        "++app->n_ref_limited;",
    ),
)

#: reaction to a bit without an entry above: stop on a fault bit, count otherwise
DEFAULT_FAULT = "app->phase = APP_STOPPED;"
DEFAULT_INFO = "++app->n_other;"

#: the demonstration run, SI units: a brake holds the trolley at ``rest_z_m`` with the muscle
#: vented; the start-up sequence (``<prefix>_startup_step``, brake fitted) pressurises, probes
#: the balance through the brake, releases it and hands over; the controller holds ``hold_s``
#: and moves to ``target_z_m``; the run passes when the final error is below ``final_tol_m``
#: and no fault bit was set.
DEMO: dict[str, float | int] = {
    "rest_z_m": 0.10,
    "target_z_m": 0.25,
    "v_max_m_per_s": 0.15,
    "a_max_m_per_s2": 0.5,
    "j_max_m_per_s3": 5.0,
    "hold_s": 0.5,
    "settle_s": 1.5,
    "final_tol_m": 1.0e-4,
    "spool_tau_s": 0.003,
    "substeps": 10,
}


def reactions(prefix: str) -> list[dict[str, object]]:
    """One entry per status bit, in bit order, for the template.

    Parameters
    ----------
    prefix : str
        C prefix.

    Returns
    -------
    list of dict
        ``name``, ``doc``, ``advice``, ``statement`` of each bit of
        :data:`pamgen.model.signals.STATUS_BITS`.
    """
    known = {r.bit: r for r in REACTIONS}
    out = []
    for name, bit, doc in STATUS_BITS:
        r = known.get(name)
        if r is None:
            fault = bool(bit & FAULT_MASK)
            advice = "no specific reaction: " + ("stop (a fault)" if fault else "count it")
            statement = DEFAULT_FAULT if fault else DEFAULT_INFO
        else:
            advice, statement = r.advice.format(p=prefix), r.statement
        out.append(
            {"name": name, "doc": doc, "advice": advice, "statement": statement.format(p=prefix)}
        )
    return out
