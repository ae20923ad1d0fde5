"""Feasibility over the operating range: rules that combine several sections (issue 27).

Each rule follows from the force balance of eq. (8), (9), (12) with the muscle's hysteresis,
``(p - p0) A(z) (1 - alpha h) = m (g + z'') + f_c tanh(z'/eps) + f_v z'``, and from the
pressure dynamics of eq. (1), ``p' = chi / V (R T mdot - p V'(z) z')``, on the whole operating
range [z_min, z_max], not at one point:

* the **pressure window** [pressure_min, pressure_max] holds the load everywhere: the hold
  pressures ``p0 + m g / (A(z) (1 +- alpha))`` (after a move down / up) lie inside it.  Below
  ``pressure_min`` is an error: the muscle pushes the load up at the lowest pressure it may
  have, an uncontrolled rise.  Above ``pressure_max`` is a warning: the pressure limit lets
  the load sink to where it is held, the top of the range is lost (and nowhere at all is the
  error of ``load.mass_kg``);
* the **load can be lowered**: the muscle only pulls, so gravity alone lowers the load, against
  the Coulomb friction and the least muscle force the window allows;
* the **valve's full flow** moves the load at the stated speed (the range-return speed, the one
  speed the file states: the planned moves are checked against the same flow by
  ``pam_traj_check``), up and down, at the hold pressure, ``mdot = p V'(z) z' / (R T)``;
* the **pressure loop stays linear against the sensor noise**: it commands
  ``p' = Kp (p_d - p)``, and the valve realises at most ``chi R T mdot_max / V(z)``, so an
  error beyond ``p'_max / Kp`` saturates it; when one standard deviation of the pressure noise
  already does, the loop is bang-bang on its own noise;
* the **mass is consistent with the muscle's force range**: the weight lies above the force
  noise of the pressure reading (six standard deviations, the margin of the controller's
  plausibility checks) and inside the window's force (the first rule).

The checks evaluate the polynomials on :data:`GRID` points plus the exact extrema of A(z).
"""

from __future__ import annotations

import functools
from typing import Any

import casadi as ca
import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.model.param_rules.base import (
    WARNING,
    _extrema,
    _fmt,
    _operating_range,
    _rule,
    _UnavailableError,
)

#: points of the grid over [z_min, z_max]
GRID = 401
#: the weight must exceed this many standard deviations of the pressure reading's force noise
#: (the margin of the controller's pressure plausibility check, model.controller_step)
NOISE_SIGMAS = 6.0
#: the pressure loop's linear range below this many noise standard deviations: a warning
LINEAR_RANGE_WARN_SIGMAS = 6.0


class _Profile:
    """A(z), V(z), V'(z) and the hold pressures on the operating range (checked values only).

    Built once per distinct input (:func:`_profile`): the rules of this module share it.
    """

    def __init__(
        self,
        z_range: tuple[float, float],
        area: tuple[float, ...],
        volume: tuple[float, ...],
        m: float,
        g: float,
        alpha: float,
        p0: float,
    ) -> None:
        lo, hi = z_range
        amin, _, amax, _ = _extrema(area, lo, hi)
        self.z = np.linspace(lo, hi, GRID)
        self.A = npoly.polyval(self.z, area)
        self.V = npoly.polyval(self.z, volume)
        self.dV = npoly.polyval(self.z, npoly.polyder(np.asarray(volume, float)))
        self.weight = m * g
        self.p0 = p0
        self.alpha = alpha
        self.a_min, self.a_max = amin, amax
        # hold pressure after a move down (the muscle gives 1 + alpha) and up (1 - alpha)
        with np.errstate(all="ignore"):
            self.p_lo = p0 + self.weight / (self.A * (1.0 + alpha))
            self.p_hi = p0 + self.weight / (self.A * (1.0 - alpha))
        self.hold_lo = p0 + self.weight / (amax * (1.0 + alpha))
        self.hold_hi = p0 + self.weight / (amin * (1.0 - alpha))
        self.flows: dict[tuple[object, ...], np.ndarray] = {}


@functools.lru_cache(maxsize=8)
def _profile_of(*key: object) -> _Profile:
    return _Profile(*key)  # type: ignore[arg-type]


def _profile(p: Any) -> _Profile:
    """The shared profile of a parameter view; skips the rule when its inputs are invalid."""
    lo, hi = _operating_range(p)
    mu, ld = p.muscle, p.load
    amin, _, _, _ = _extrema(mu.area_coeffs, lo, hi)
    if not amin > 0:
        raise _UnavailableError("muscle.area_coeffs")  # reported by the positivity rule
    alpha, m, g = mu.hysteresis_fraction, ld.mass_kg, ld.gravity_m_per_s2
    if not (m > 0 and g > 0 and 0.0 <= alpha < 1.0):
        raise _UnavailableError("load")  # reported by the sign and range rules
    key = (lo, hi), tuple(mu.area_coeffs), tuple(mu.volume_coeffs), m, g, alpha
    return _profile_of(*key, p.gas.ambient_pressure_Pa)


def _spans(z: np.ndarray, ok: np.ndarray) -> str:
    """``[a, b] m`` of the grid points where ``ok`` holds (first and last), or "nowhere"."""
    if not ok.any():
        return "nowhere"
    idx = np.flatnonzero(ok)
    return f"only on [{z[idx[0]]:.4f}, {z[idx[-1]]:.4f}] m"


@_rule(
    "controller.pressure_max_Pa",
    "the pressure window should hold the load everywhere in [z_min_m, z_max_m]: "
    "p0 + m g / (A(z) (1 - muscle.hysteresis_fraction)) <= pressure_max_Pa (the hold pressure "
    "after a move up; A(z) falls with z, so the top of the range needs the most; above, the "
    "pressure limit lets the load sink to where it is held)",
    WARNING,
    derived=True,
)
def _window_top(p: Any) -> str | None:
    pr = _profile(p)
    pmax = p.controller.pressure_max_Pa
    if pr.p_hi[0] > pmax:
        return None  # nowhere: load.mass_kg's rule reports the muscle that cannot hold it
    if pr.hold_hi <= pmax:
        return None
    return (
        f"hold pressure {pr.hold_hi:.6g} Pa at the top > {_fmt(pmax)} Pa: held "
        f"{_spans(pr.z, pr.p_hi <= pmax)}"
    )


@_rule(
    "controller.pressure_min_Pa",
    "the pressure window must hold the load everywhere in [z_min_m, z_max_m]: "
    "pressure_min_Pa <= p0 + m g / (A(z) (1 + muscle.hysteresis_fraction)) (the hold pressure "
    "after a move down; above it the muscle pushes the load up even at pressure_min_Pa)",
    derived=True,
)
def _window_bottom(p: Any) -> str | None:
    pr = _profile(p)
    pmin = p.controller.pressure_min_Pa
    if pr.hold_lo >= pmin:
        return None
    return (
        f"hold pressure {pr.hold_lo:.6g} Pa at the bottom < {_fmt(pmin)} Pa: held "
        f"{_spans(pr.z, pr.p_lo >= pmin)}"
    )


@_rule(
    "load.coulomb_friction_N",
    "gravity must lower the load against the Coulomb friction everywhere in the range (the "
    "muscle only pulls): f_c < m g - (pressure_min_Pa - p0) A(z) (1 + hysteresis_fraction)",
    derived=True,
)
def _lowerable(p: Any) -> str | None:
    pr = _profile(p)
    fc, pmin = p.load.coulomb_friction_N, p.controller.pressure_min_Pa
    if not fc >= 0 or pr.hold_lo < pmin:
        return None  # a negative f_c, or a window above the hold pressure: reported above
    least = (pmin - pr.p0) * pr.A * (1.0 + pr.alpha)  # the least muscle force of the window
    room = pr.weight - least
    i = int(np.argmin(room))
    if fc < room[i]:
        return None
    if least[i] <= 0.0:
        return f"f_c = {_fmt(fc)} N >= weight m g = {pr.weight:.6g} N"
    return (
        f"f_c = {_fmt(fc)} N >= m g - {least[i]:.4g} N (pressure_min_Pa) = {room[i]:.4g} N at "
        f"z = {pr.z[i]:.4f} m"
    )


def _full_flow(p: Any, pr: _Profile, which: str, voltage: float) -> np.ndarray:
    """|mdot| of the valve fully open at ``voltage`` at the hold pressures ``pr.p_lo/p_hi``."""
    g, v = p.gas, p.valve
    key = (which, voltage, v.area_gain_m2_per_V, v.zero_shift_V, v.deadzone_halfwidth_V,
           v.flow_law, v.critical_ratio, g.heat_capacity_ratio, g.R_J_per_kgK, g.T_K,
           g.supply_T_K, g.supply_pressure_Pa)  # fmt: skip
    if key not in pr.flows:
        # here, not at the top: the independent plant validates its rig with the loader
        # (design=False, these rules not run) and must not load the controller's valve model
        from pamgen.model.valve_flow import valve_mass_flow

        pressure = pr.p_hi if which == "hi" else pr.p_lo
        flow = valve_mass_flow(ca.DM(pressure), voltage, p)
        pr.flows[key] = np.abs(np.asarray(flow, float).ravel())
    return pr.flows[key]


def _held(p: Any, pr: _Profile) -> np.ndarray:
    """Grid points where the window holds the load (the valve rules look only there)."""
    c = p.controller
    return (pr.p_lo >= c.pressure_min_Pa) & (pr.p_hi <= c.pressure_max_Pa)


def _valve_speeds(p: Any, pr: _Profile) -> tuple[np.ndarray, np.ndarray]:
    """Fastest lift and lowering the valve's full flow supports at each z, m/s.

    ``inf`` where V'(z) <= 0 (a warning of its own) or where the window does not hold the load
    (the window rules' error).
    """
    gas, v = p.gas, p.valve
    rt = gas.R_J_per_kgK * gas.T_K
    up = _full_flow(p, pr, "hi", v.voltage_max_V) * rt
    down = _full_flow(p, pr, "lo", v.voltage_min_V) * rt
    use = (pr.dV > 0) & _held(p, pr)
    with np.errstate(divide="ignore", invalid="ignore"):
        v_up = np.where(use, up / (pr.p_hi * pr.dV), np.inf)
        v_down = np.where(use, down / (pr.p_lo * pr.dV), np.inf)
    return v_up, v_down


@_rule(
    "valve.area_gain_m2_per_V",
    "the valve's full flow must move the load at controller.range_return_speed_m_per_s "
    "everywhere in the range, up (filling from the supply) and down (venting), at the hold "
    "pressure: mdot = p V'(z) z' / (R T) (eq. 1 at constant pressure)",
    derived=True,
)
def _valve_speed(p: Any) -> str | None:
    speed = p.controller.range_return_speed_m_per_s
    if not speed > 0:
        return None  # 0 selects hold: no speed is stated
    pr = _profile(p)
    v_up, v_down = _valve_speeds(p, pr)
    worst = []
    for name, vs in (("up", v_up), ("down", v_down)):
        i = int(np.argmin(vs))
        if not vs[i] >= speed:
            worst.append(f"{name} {vs[i]:.4g} m/s at z = {pr.z[i]:.4f} m")
    if not worst:
        return None
    return f"supports only {', '.join(worst)} < {_fmt(speed)} m/s"


@_rule(
    "load.viscous_friction_Ns_per_m",
    "the friction at the speed the valve's full flow lowers the load at must stay below what "
    "lowers it, everywhere in the range: f_c + f_v v_valve < m g - (pressure_min_Pa - p0) "
    "A(z) (1 + hysteresis_fraction) (else the bearing, not the valve, limits the rig's speed: "
    "a damper, or a unit mistake)",
    derived=True,
)
def _viscous_lowerable(p: Any) -> str | None:
    pr = _profile(p)
    fc, fv = p.load.coulomb_friction_N, p.load.viscous_friction_Ns_per_m
    pmin = p.controller.pressure_min_Pa
    if not (fv > 0 and fc >= 0) or pr.hold_lo < pmin:
        return None  # no viscous friction, or reported by the rules above
    room = pr.weight - (pmin - pr.p0) * pr.A * (1.0 + pr.alpha) - fc
    if not np.all(room > 0):
        return None  # the Coulomb friction alone: the rule above
    _, v_down = _valve_speeds(p, pr)
    v_valve = float(np.min(v_down))
    if not np.isfinite(v_valve):
        return None
    terminal = room / fv  # the fastest the load falls against the friction
    i = int(np.argmin(terminal))
    if terminal[i] >= v_valve:
        return None
    return (
        f"the load falls at most at {terminal[i]:.4g} m/s at z = {pr.z[i]:.4f} m, the valve "
        f"vents for {v_valve:.4g} m/s"
    )


def _linear_range(p: Any) -> tuple[float, float]:
    """Smallest pressure error the valve's full flow corrects at the rate Kp, Pa, and its z."""
    pr = _profile(p)
    gas, v, kp = p.gas, p.valve, p.controller.force_loop_gain_per_s
    if not kp > 0:
        raise _UnavailableError("controller.force_loop_gain_per_s")
    rate = gas.polytropic_exponent * gas.R_J_per_kgK * gas.T_K / pr.V
    fill = _full_flow(p, pr, "hi", v.voltage_max_V) * rate
    vent = _full_flow(p, pr, "lo", v.voltage_min_V) * rate
    lin = np.where(_held(p, pr), np.minimum(fill, vent) / kp, np.inf)
    i = int(np.argmin(lin))
    return float(lin[i]), float(pr.z[i])


@_rule(
    "valve.area_gain_m2_per_V",
    "the pressure loop must stay linear against the pressure noise: the valve's full flow, "
    "chi R T mdot_max / V(z), must correct an error of one noise standard deviation at the rate "
    "controller.force_loop_gain_per_s (else the noise alone saturates the valve)",
    derived=True,
)
def _linear_vs_noise(p: Any) -> str | None:
    sigma = p.sensors.pressure_noise_Pa
    if not sigma > 0:
        return None
    lin, z = _linear_range(p)
    if lin >= sigma:  # also inf: the window holds the load nowhere (its own error)
        return None
    return f"linear up to {lin:.4g} Pa at z = {z:.4f} m < noise {_fmt(sigma)} Pa"


@_rule(
    "valve.area_gain_m2_per_V",
    f"should keep the pressure loop linear beyond {LINEAR_RANGE_WARN_SIGMAS:g} noise standard "
    "deviations (chi R T mdot_max / V(z) / Kp): a smaller valve or a larger Kp saturates the "
    "valve on noise peaks",
    WARNING,
    derived=True,
)
def _linear_margin(p: Any) -> str | None:
    sigma = p.sensors.pressure_noise_Pa
    if not sigma > 0:
        return None
    lin, z = _linear_range(p)
    if lin < sigma or not lin < LINEAR_RANGE_WARN_SIGMAS * sigma:
        return None  # below one sigma: the error above
    return f"linear up to {lin:.4g} Pa at z = {z:.4f} m = {lin / sigma:.3g} noise sigmas"


@_rule(
    "load.mass_kg",
    f"must be consistent with the muscle's force range: the weight m g must exceed "
    f"{NOISE_SIGMAS:g} standard deviations of the pressure reading's noise as force, "
    f"{NOISE_SIGMAS:g} sensors.pressure_noise_Pa A(z), everywhere in the range (a lighter "
    "load is lost in the force noise; a mass in tonnes or grams for kg?)",
    derived=True,
)
def _mass_resolved(p: Any) -> str | None:
    pr = _profile(p)
    sigma = p.sensors.pressure_noise_Pa
    if not sigma >= 0:
        return None
    noise = NOISE_SIGMAS * sigma * pr.a_max
    if pr.weight > noise:
        return None
    return f"weight {pr.weight:.4g} N <= {noise:.4g} N of force noise at the largest A(z)"
