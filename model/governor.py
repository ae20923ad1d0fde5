"""The reference governor: a stage before the tracking law that keeps the reference feasible.

``pam_ctrl_step`` runs it before the law, on the caller's reference (a planned move, the FMU's
``ref.*`` inputs, a user's own generator), and gives the tracking law
(:mod:`pamgen.model.controller_step`) the *governed* reference. In the terms of Garone, Di
Cairano and Kolmanovsky (2017, "Reference and command governors for systems with constraints: a
survey") it is a filter-type governor with a one-step admissibility test. Its envelope is the
one ``pam_traj_check`` checks plans against (:func:`pamgen.model.envelope.requirement`): the
pressure limits, and :data:`~pamgen.model.envelope.FLOW_USE` of the valve's full flow, here at
the *measured* pressure. Each sample (docs/governor.md):

1. **Pass-through.**  The caller's sample is used as it is when it is valid (finite, inside the
   operating range and the rig's kinematic bounds), *fits* (needs a pressure inside the limits
   and a mass flow inside the usable flow), heads to neither end of the range faster than the
   rig could still stop it there, and continues the previous governed sample with a
   motion the rig can make in one sample.  A feasible reference is never altered.
2. **Otherwise a tracker acts** (REF_LIMITED).  The governed reference (z, z', z'') is a triple
   integrator of its jerk, driven toward a target by a braking curve (the largest velocity
   from which the jerk- and acceleration-limited braking stops at the target) and, inside it,
   the time-optimal discrete filter of Zanasi, Guarino Lo Bianco and Tonielli (2000) on the
   velocity and the acceleration, with the target's jerk fed forward.  Velocity, acceleration
   and jerk stay inside the envelope at the governed sample, and toward either end of the
   range the velocity stays inside the same braking curve from that end.
3. **The target** is the caller's sample (clamped into the range; derivatives beyond the
   kinematic bounds count as zero) once it has fitted for :data:`FIT_SAMPLES` samples in a
   row, or whenever it is at rest: then steps and jumps are joined as fast as the envelope
   allows.  A reference that keeps leaving the envelope (a sine too fast or too large for the
   rig) is instead followed through a low-pass of :data:`LOWPASS_RATE_PER_S`: the rig then
   moves less, about the same mean (a tracker at its limits would rectify an oscillation, as
   the rig rises faster than it falls), and never runs away.
4. Once the caller's reference fits and the governed one has caught up with it within one
   sample's motion, pass-through resumes.

A non-finite sample is passed on (the law reports FAULT_REF and commands the safe voltage) while
the governed reference comes to rest.  The state (:data:`pamgen.model.signals.GOVERNOR_STATE`)
is the previous governed sample, the low-pass and the count of fitting samples; a state that is
non-finite or beyond :data:`STATE_MARGIN` times the rig's bounds restarts at rest at the
measured position.
"""

from __future__ import annotations

from typing import Any

import casadi as ca

from pamgen.model import signals as sg
from pamgen.model.envelope import FLOW_USE
from pamgen.model.governor_tracker import limits, stops_in_range, track
from pamgen.model.logic import FINITE_LIMIT, all_of, clip, finite, only_if
from pamgen.model.measured_flow import measured_flow_capacity

#: a governor state this many times beyond the rig's bounds is lost (as the law's own state)
STATE_MARGIN = 100.0
#: rate of the critically damped low-pass through which a reference that does not fit is
#: followed, 1/s
LOWPASS_RATE_PER_S = 3.0
#: the target's blend from the low-pass to the caller's reference falls to 0 in this time once
#: the reference does not fit, s
BLEND_DROP_S = 0.05
#: and in this time while the reference fits but the tracker trails it by STRAIN_M, s
BLEND_FALL_S = 1.0
#: it rises back to 1 in this time once the reference has fitted for FIT_HOLD_S, s
BLEND_RISE_S = 3.0
#: the blend rises only after the reference fitted this long without a break, s
FIT_HOLD_S = 0.5
#: the tracker strains when it trails its target by more than this, m
STRAIN_M = 5.0e-3


def _range_mid_stroke(prm: Any) -> tuple[Any, Any]:
    """The operating range's middle and length, m."""
    c = prm.controller
    return 0.5 * (c.z_min_m + c.z_max_m), c.z_max_m - c.z_min_m


def reference_valid(prm: Any, plaus: list[Any], r: Any) -> Any:
    """The sample is finite, inside [z_min, z_max] and inside the rig's kinematic bounds.

    Valid implies finite: the bounds are taken at most :data:`~pamgen.model.logic.FINITE_LIMIT`
    (no plausible rig reaches it), and the range's ends are finite parameters.
    """
    c = prm.controller
    # each bound at most FINITE_LIMIT (parameter-only: hoisted out of the step): a valid
    # sample is then finite
    a_pl, v_pl, j_pl = (ca.fmin(plaus[i], FINITE_LIMIT) for i in range(3))
    return all_of(
        [
            r[0] >= c.z_min_m,
            r[0] <= c.z_max_m,
            ca.fabs(r[1]) <= v_pl,
            ca.fabs(r[2]) <= a_pl,
            ca.fabs(r[3]) <= j_pl,
        ]
    )


def governor_initial_state(
    prm: Any, plaus: list[Any], y: Any, r: Any, transparent: bool = True
) -> list[Any]:
    """The governor's state at a hand-over (GOVERNOR_STATE layout).

    The caller's sample when it is valid (:func:`reference_valid`) and ``transparent``,
    counted as fitting: the governor starts transparent, as the law's ``ctrl_init`` starts its
    estimate at the reference.  Otherwise rest at the measured position clamped into the range
    (the range's middle without a finite measurement): a lost state mid-run restarts there, so
    the governed reference does not jump away from the load (it then joins the caller's).
    """
    c = prm.controller
    ok = reference_valid(prm, plaus, r) if transparent else ca.SX(0.0)
    mid, _ = _range_mid_stroke(prm)
    z_rest = ca.if_else(finite(y[0]), clip(y[0], c.z_min_m, c.z_max_m), mid)
    z0 = ca.if_else(ok, r[0], z_rest)
    v0 = ca.if_else(ok, r[1], 0.0)
    return [z0, v0, ca.if_else(ok, r[2], 0.0), z0, v0, 1.0, FIT_HOLD_S]


def _state_plausible(prm: Any, plaus: list[Any], gs: list[Any]) -> list[Any]:
    """The tests that every governor state is within STATE_MARGIN x the rig's bounds.

    One flag per test (false for NaN and inf), in the state's order: the governed sample's
    three first, then the low-pass, the blend and the fit time (:func:`governor_step`'s test
    at rest takes the last six).
    """
    mid, stroke = _range_mid_stroke(prm)
    return [
        ca.fabs(gs[0] - mid) <= STATE_MARGIN * stroke,
        ca.fabs(gs[1]) <= STATE_MARGIN * plaus[1],
        ca.fabs(gs[2]) <= STATE_MARGIN * plaus[0],
        ca.fabs(gs[3] - mid) <= STATE_MARGIN * stroke,
        ca.fabs(gs[4]) <= STATE_MARGIN * plaus[1],
        gs[5] >= 0.0,
        gs[5] <= 1.0,
        gs[6] >= 0.0,
        gs[6] <= FIT_HOLD_S,
    ]


def _rest_preconditions(prm: Any, plaus: list[Any]) -> Any:
    """The parameter-only flag the tests at rest and idle rest on (hoisted: no per-sample cost).

    The plausibility bounds ``[a, v, j]`` are >= 0 (a zero velocity, acceleration or jerk is
    then inside them), and both ends of the range pass the state test of a governed position
    (``|z - mid| <= STATE_MARGIN * stroke``), so every position inside the range does: the
    rounded ``z - mid`` is monotonic in ``z``.  A hand-set NaN or negative bound, or a range
    whose middle or length is not finite, leaves the sample to the step.
    """
    c = prm.controller
    mid, stroke = _range_mid_stroke(prm)
    return all_of(
        [plaus[0] >= 0.0, plaus[1] >= 0.0, plaus[2] >= 0.0]
        + [ca.fabs(end - mid) <= STATE_MARGIN * stroke for end in (c.z_min_m, c.z_max_m)]
    )


def _and_then(cond: Any, rest: Any) -> Any:
    """``cond and rest`` as a select on ``cond``, the same flag when ``rest`` is a flag (0 or 1).

    The printer computes ``rest`` only where ``cond`` holds (a guarded block).
    """
    return ca.if_else(only_if(cond), rest, 0.0)


def _fits(prm: Any, plaus: list[Any], r: Any, full: tuple[Any, Any]) -> Any:
    """The caller's sample is valid and fits the envelope at its own position and velocity.

    It fits when its pressure is inside the limits and its mass flow inside the valve's
    *full* flow at the measured pressure (``full``: out, in): the governor steps in only where
    the rig cannot follow at all; between FLOW_USE and the full flow the law's own authority
    is spent, as a planned move inside the envelope never does (its 20 % is for the model's
    errors: a fig5 plan needs 72 % of the nominal rig's flow, a drawn plant more).  The flow
    test is the jerk's: the sample's jerk inside the interval whose flow, at its acceleration,
    is inside ``full`` (the flow is affine in the jerk, rising).  Returns (fits, the limits at
    the sample with the full flow).
    """
    zr, vr, ar, jr = (r[i] for i in range(len(sg.REF)))
    # at the sample itself: the limits matter only for a valid sample (every use is and-ed with
    # ``valid``), which is inside the range and the velocity bound already
    at_r = limits(prm, zr, vr, ar, full)
    valid = reference_valid(prm, plaus, r)
    pressure_ok = ca.logic_and(ar >= at_r.a_lo, ar <= at_r.a_hi)
    flow_ok = ca.logic_and(jr >= at_r.j_lo, jr <= at_r.j_hi)
    return all_of([valid, pressure_ok, flow_ok]), at_r


def governor_step(
    prm: Any,
    plaus: list[Any],
    gs_in: Any,
    y: Any,
    r: Any,
    flow: tuple[Any, Any] | None = None,
) -> dict[str, Any]:
    """Symbolic body of the governor kernel; returns the governed reference and the state.

    Parameters
    ----------
    prm : SimpleNamespace
        Parameter view.
    plaus : list
        The plausibility bounds ``[a, v, j, mdot]`` (the gains' ``plaus`` block).
    gs_in : casadi.SX
        Governor state of the previous sample (GOVERNOR_STATE layout).
    y : casadi.SX
        Measurement ``[z, p]`` (the pressure reading, before the offset correction).
    r : casadi.SX
        The caller's reference: position, velocity, acceleration, jerk.
    flow : tuple, optional
        The valve's full inflow and outflow at the measured pressure, kg/s, when the caller
        computed it (:func:`pamgen.model.measured_flow.measured_flow_capacity`, the printed
        kernel's ``valve_flow`` input); computed here from ``y`` when omitted.

    Returns
    -------
    dict
        ``ref`` (the governed reference, REF layout), ``state`` (GOVERNOR_STATE of the next
        sample), ``limited`` (1 while the tracker acts on a finite sample, else 0), ``lost``
        (1 when the state was non-finite or implausible and was re-initialised); ``rest``
        (the same condition as ``still`` from the raw state and the sample alone) with
        ``at_rest_ref`` and ``at_rest_state``, the outputs there (``limited`` and ``lost``
        are 0); ``idle`` (``rest`` with the low-pass at the governed sample, the blend 1 and
        the fit time at its hold: the outputs at rest are then the sample and the state
        itself); for the tests ``still`` (the sample and the governed sample at rest at the
        same position, which passes without the envelope's tests) and ``held_full`` (those
        tests).
    """
    c = prm.controller
    T = c.sample_period_s
    a_pl, v_pl, j_pl = plaus[0], plaus[1], plaus[2]
    # --- a lost state restarts from this sample (the caller's reference or the measurement)
    gs = [gs_in[i] for i in range(len(sg.GOVERNOR_STATE))]
    state_tests = _state_plausible(prm, plaus, gs)
    ok_state = all_of(state_tests)
    fresh = governor_initial_state(prm, plaus, y, r, transparent=False)
    z_g, v_g, a_g, z_lp, v_lp, blend, fit_t = (
        ca.if_else(ok_state, x, f) for x, f in zip(gs, fresh, strict=True)
    )

    # --- the valve's full flow at the measured pressure (model.measured_flow: a non-finite
    # reading, a fault of the law, counts as pressure_max): the flow law the law itself uses (a
    # fitted flow function in a specialised build)
    cap_in, m_out = measured_flow_capacity(y, prm) if flow is None else flow
    cap_out = -m_out
    # the tracker moves within FLOW_USE of it (the rest is the law's authority); a sample
    # passes within the full flow
    use = (-FLOW_USE * cap_out, FLOW_USE * cap_in)

    # --- the caller's sample: valid, fitting, continuing the last sample
    zr, vr, ar, jr = (r[i] for i in range(len(sg.REF)))
    valid = reference_valid(prm, plaus, r)
    # a valid sample is finite (reference_valid): the four finiteness tests are needed only
    # when it is not (a guarded block in the C)
    finite_r = ca.if_else(valid, 1.0, all_of([finite(zr), finite(vr), finite(ar), finite(jr)]))
    fits_full, at_r = _fits(prm, plaus, r, (-cap_out, cap_in))
    # heading to an end of the range no faster than the rig could still stop it there (the
    # envelope's braking, or the sample's own deceleration); else the tracker takes over
    # while it can, braking within WALL_SHARE of its authority (model.governor_tracker)
    ends = (c.z_min_m, c.z_max_m)
    # (as the limits: only a valid sample's matters, inside the range and the bounds)
    stops = stops_in_range(at_r, zr, vr, ar, ends)
    dz = zr - z_g - 0.5 * T * (v_g + vr)
    dv = vr - v_g - 0.5 * T * (a_g + ar)
    da = ar - a_g - T * jr
    # the pass test, the and of its parts, as nested selects (guarded blocks in the C, each
    # computed only where the parts before it hold): the state and the fit first, then the
    # continuation of the velocity and the acceleration (the fit's limits), of the position
    # (the velocity limits), and last the stop before the range's end (its square root)
    held_full = _and_then(
        ca.logic_and(ok_state, fits_full),
        _and_then(
            all_of(
                [
                    ca.fabs(dv) <= T * 0.5 * (at_r.a_hi - at_r.a_lo),
                    ca.fabs(da) <= T * 0.5 * (at_r.j_hi - at_r.j_lo),
                ]
            ),
            _and_then(ca.fabs(dz) <= T * ca.fmax(at_r.v_hi, -at_r.v_lo), stops),
        ),
    )
    at_rest = all_of([valid, vr == 0.0, ar == 0.0, jr == 0.0])
    # a sample at rest where the governed sample rests (the usual sample before and after a
    # move) passes every test without the envelope: at zero velocity, acceleration and jerk
    # its pressure and flow tests hold by construction (the acceleration limits bracket 0, the
    # flow it needs is 0, inside the valve's [out, in]), the rig can stop it (it is stopped),
    # and it continues the governed sample (dz = dv = da = 0 against limits >= 0).  The
    # envelope's work is then not needed (the printer guards it by the condition)
    still = all_of([at_rest, ok_state, zr == z_g, v_g == 0.0, a_g == 0.0])
    fits = ca.if_else(still, 1.0, fits_full)
    held = ca.if_else(still, 1.0, held_full)

    # --- the target: the caller's sample, or its low-pass while it does not fit (1 at rest:
    # a held reference is joined directly)
    z_c = ca.if_else(finite_r, clip(zr, c.z_min_m, c.z_max_m), z_g)
    v_c, a_c, j_c = (ca.if_else(valid, x, 0.0) for x in (vr, ar, jr))
    w = LOWPASS_RATE_PER_S
    a_lp = w * w * (z_c - z_lp) - 2.0 * w * v_lp
    # (a non-finite sample: the target is rest at the governed position, joined at once)
    b = ca.if_else(ca.logic_or(at_rest, ca.logic_not(finite_r)), 1.0, blend)
    target = (
        b * z_c + (1.0 - b) * z_lp,
        b * v_c + (1.0 - b) * v_lp,
        b * a_c + (1.0 - b) * a_lp,
        b * j_c,
    )
    # the low-pass restarts from the caller's sample while it is held or at rest, and from
    # rest at the governed position while the sample is not finite
    sync = ca.logic_or(at_rest, ca.logic_not(finite_r))

    # --- the tracker (model.governor_tracker), inside the envelope at the governed sample
    at_g = limits(prm, clip(z_g, c.z_min_m, c.z_max_m), v_g, a_g, use)
    j_f = clip(track((z_g, v_g, a_g), target, at_g, T, ends), -j_pl, j_pl)
    z_f = clip(z_g + T * v_g + (0.5 * T * T) * a_g + (T * T * T / 6.0) * j_f, c.z_min_m, c.z_max_m)
    v_f = clip(v_g + T * a_g + (0.5 * T * T) * j_f, -v_pl, v_pl)
    a_f = clip(a_g + T * j_f, -a_pl, a_pl)

    # the tracker's work is needed only when the sample is not held: every select of its
    # values has a condition that implies ``acting`` (a guarded block in the C)
    acting = only_if(ca.logic_not(held))
    # (the low-pass and the blend below as well: while the sample is held they restart from
    # it, so their updates, the target and the test at rest are the tracker's work; the held
    # sample's restart is the outer condition, so that their work is a block of its own)
    sync_all = ca.logic_or(held, sync)
    z_lp_next = ca.if_else(sync_all, z_c, z_lp + T * v_lp + (0.5 * T * T) * a_lp)
    v_lp_next = ca.if_else(sync_all, v_c, v_lp + T * a_lp)
    limited = ca.logic_and(finite_r, acting)
    raw = [zr, vr, ar, jr]
    out = [ca.if_else(limited, f, x) for f, x in zip([z_f, v_f, a_f, j_f], raw, strict=True)]
    state = [ca.if_else(acting, f, x) for f, x in zip([z_f, v_f, a_f], raw[:3], strict=True)]
    # the blend falls at once while the caller's sample does not fit, slowly while the
    # tracker trails its target, and rises back after FIT_HOLD_S of fitting: a reference that
    # leaves the envelope once per cycle keeps it at 0 (no modulation within a cycle, which
    # would move the mean); it is 1 while the reference is held
    fit_t_next = ca.if_else(fits, ca.fmin(fit_t + T, FIT_HOLD_S), 0.0)
    trails = ca.fabs(target[0] - z_g) > STRAIN_M
    blend_f = ca.if_else(
        ca.logic_not(fits),
        ca.fmax(blend - T / BLEND_DROP_S, 0.0),
        ca.if_else(
            trails,
            ca.fmax(blend - T / BLEND_FALL_S, 0.0),
            ca.if_else(fit_t >= FIT_HOLD_S - T, ca.fmin(blend + T / BLEND_RISE_S, 1.0), blend),
        ),
    )
    state += [z_lp_next, v_lp_next, ca.if_else(acting, blend_f, 1.0), fit_t_next]
    lost = ca.logic_not(ok_state)

    # --- the sample at rest where the governed sample rests (``still``), tested on the raw
    # state: ``rest`` implies ``still`` and equals it unless a precondition fails (it implies the
    # sample valid and the governor state plausible: zero velocity, acceleration and jerk
    # inside bounds it checks are >= 0, a governed position inside the range; the six state
    # tests it does not imply are its own), and there the
    # outputs above are ``at_rest_*``: the caller's sample passes, the low-pass restarts from
    # it, the blend is 1, the fit time runs on, no status.  pam_ctrl_step tests ``rest`` first
    # and then needs none of the work above (GovernorKernels.rest, .at_rest)
    # (the sample and the governed sample at rest at one position inside the range: the
    # tests the one below shares with idle's)
    resting = [vr == 0.0, ar == 0.0, jr == 0.0, zr >= c.z_min_m, zr <= c.z_max_m]
    resting += [zr == gs[0], gs[1] == 0.0, gs[2] == 0.0]
    # the bounds and the range the implications above rest on (pam_gains_compute's bounds are
    # positive; a hand-set NaN or negative one, or a range without a finite middle, leaves the
    # sample to the step, which then loses the state as before)
    pre = _rest_preconditions(prm, plaus)
    rest = all_of(resting + state_tests[3:] + [pre])
    at_rest_state = [zr, vr, ar, clip(zr, c.z_min_m, c.z_max_m), vr, 1.0]
    at_rest_state.append(ca.fmin(gs[6] + T, FIT_HOLD_S))
    # --- the governor idle: at rest (``rest``'s tests on the sample and the governed sample)
    # with the low-pass resting there too, the blend 1 and the fit time at its hold.  That
    # implies ``rest`` (the six state tests that idle leaves out hold for these values under
    # the same preconditions), and the outputs at rest then equal the state as numbers (a
    # zero's sign may be the sample's there) when the fit time's sum stays at its hold (T >= 0
    # or NaN: one more parameter-only flag): the governor passes the sample and keeps its state
    # (GovernorKernels.idle)
    hold_kept = ca.fmin(FIT_HOLD_S + T, FIT_HOLD_S) == FIT_HOLD_S
    idle = all_of(
        resting
        + [gs[3] == gs[0], gs[4] == 0.0, gs[5] == 1.0, gs[6] == FIT_HOLD_S]
        + [ca.logic_and(pre, hold_kept)]
    )
    return {
        "ref": ca.vertcat(*out),
        "state": ca.vertcat(*state),
        "limited": limited,
        "lost": lost,
        # the tests without the shortcut at rest (not printed: its soundness is tested)
        "held_full": held_full,
        "still": still,
        "rest": rest,
        "idle": idle,
        "at_rest_ref": ca.vertcat(*raw),
        "at_rest_state": ca.vertcat(*at_rest_state),
    }
