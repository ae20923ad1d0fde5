"""The search of ``pamgen tune``: pole sets of one rig, their margins, noise and bandwidth.

A design keeps the *shape* of the parameter file's poles and scales it: the tracking poles
P_i = a r_i (r_i = P_i / P_0 of the file, P_0 its slowest), the observer poles O_j = b s_j
likewise, the velocity estimator's triple pole c.  The search runs on the linearised loop
(:mod:`pamgen.model.loop_linear`: the sample time, the computation delay, the spool lag and
the zero-order hold are in it):

1. the velocity pole c: the fastest whose noise-driven valve activity
   (:func:`pamgen.model.loop_noise.valve_noise`: encoder quantisation and pressure noise)
   stays within the budget;
2. the front: for tracking scales a on a geometric grid, the observer scale b that maximises
   the worst phase margin over the screening points (a scan, then a golden section in log b).
   The worst phase margin falls as the tracking loop speeds up: the front is the trade-off
   between margin and bandwidth that :mod:`pamgen.sim.tune` chooses from.

The screening points are few (:data:`SCREEN_FRACTIONS`); :mod:`pamgen.sim.tune` verifies each
design it reports on the whole grid of ``pamgen analyze``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pamgen.core.resources import planner_defaults
from pamgen.model.loop_linear import AnalysisError, Linearizer, LoopSettings
from pamgen.model.loop_margins import in_envelope, margins_and_response
from pamgen.model.loop_noise import ValveNoise, tracking_bandwidth, valve_noise
from pamgen.model.parameters import RigParams

#: screening points: (fraction of the operating range, fraction of the fig5 move's velocity)
SCREEN_FRACTIONS = ((0.8, 1.0), (0.0, -1.0), (0.5, 1.0 / 30.0), (0.5, 0.0), (1.0, 0.0))
#: the noise's operating point: mid-range, a third of the move's velocity (moving: linear)
NOISE_FRACTION = (0.5, 1.0 / 3.0)
#: slowest observer pole at least this times the fastest tracking pole
OBSERVER_SEPARATION = 1.5
#: fastest pole magnitude times Ts: the rule of the parameter file (design resolved)
DESIGN_RATE_TS = 0.2
#: fastest velocity-estimator pole magnitude times Ts
VELOCITY_RATE_TS = 0.9
#: observer scales of the first scan; golden-section steps after it; bisection steps of c
SCAN_POINTS, GOLDEN_STEPS, BISECTION_STEPS = 7, 5, 8


class TuneError(ValueError):
    """No pole set of the searched family meets the requirements."""


@dataclass(frozen=True)
class Design:
    """One pole set: tracking P (3), observer O (2), velocity estimator (triple), all 1/s."""

    tracking: tuple[float, ...]
    observer: tuple[float, ...]
    velocity: float

    def apply(self, params: RigParams) -> RigParams:
        """``params`` with these poles."""
        return params.replace(
            controller__tracking_poles_per_s=self.tracking,
            controller__observer_poles_per_s=self.observer,
            controller__velocity_observer_pole_per_s=self.velocity,
        )

    @classmethod
    def of(cls, params: RigParams) -> Design:
        """The poles of ``params``."""
        c = params.controller
        return cls(
            tuple(c.tracking_poles_per_s),
            tuple(c.observer_poles_per_s),
            c.velocity_observer_pole_per_s,
        )

    def bandwidth(self) -> float:
        """Tracking bandwidth, rad/s (:func:`pamgen.model.loop_noise.tracking_bandwidth`)."""
        return tracking_bandwidth(self.tracking)


@dataclass(frozen=True)
class Screen:
    """The worst margins of a design over the screening points."""

    phase_margin_deg: float
    gain_margin_dB: float
    stable: bool

    @property
    def score(self) -> float:
        """The worst phase margin, -inf when unstable or without a margin."""
        return self.phase_margin_deg if self.stable else -math.inf


def _shape(poles: tuple[float, ...]) -> tuple[float, ...]:
    """Ratios of the poles to the slowest (>= 1), from a file's poles."""
    mags = [abs(p) for p in poles]
    return tuple(m / min(mags) for m in mags)


class DesignSpace:
    """The pole family of one rig and the cached evaluations of its members.

    Parameters
    ----------
    params : RigParams
        The rig (its poles give the family's shape and the starting point).
    settings : LoopSettings, optional
        Spool lag, computation delay, plant substeps of the linearisation.
    noise_budget_V : float, optional
        Largest RMS of the noise-driven valve command; default: the encoder's share may not
        exceed the pressure noise's (``total <= sqrt(2) * pressure share``).
    """

    def __init__(
        self,
        params: RigParams,
        settings: LoopSettings | None = None,
        noise_budget_V: float | None = None,
    ) -> None:
        self.params = params
        self.settings = settings or LoopSettings()
        self.lin = Linearizer(params, self.settings)
        c = params.controller
        self.Ts = c.sample_period_s
        self.r_track, self.r_obs = _shape(c.tracking_poles_per_s), _shape(c.observer_poles_per_s)
        self.noise_budget_V = noise_budget_V
        self.screen_points = self._points(SCREEN_FRACTIONS)
        self.noise_point = self._points((NOISE_FRACTION,))[0]
        self._screens: dict[Design, Screen] = {}
        self._noise: dict[Design, ValveNoise] = {}

    def _points(self, fractions: tuple[tuple[float, float], ...]) -> list[tuple[float, float]]:
        c, v_max = self.params.controller, planner_defaults()[0]
        out = []
        for fz, fv in fractions:
            z = c.z_min_m + fz * (c.z_max_m - c.z_min_m)
            v = fv * v_max
            while v != 0.0 and not in_envelope(self.params, z, v) and abs(v) > 1e-3:
                v *= 0.5  # the envelope ends below this speed here: the fastest it allows
            out.append((float(z), float(v)))
        return out

    def design(self, a: float, b: float, c: float) -> Design:
        """The family's member with slowest tracking pole -a, slowest observer pole -b, c."""
        return Design(
            tuple(-a * r for r in self.r_track), tuple(-b * r for r in self.r_obs), -float(c)
        )

    def linearizer(self, d: Design) -> Linearizer:
        """The linearizer of ``d`` (the shared Jacobians of the rig)."""
        return self.lin.retuned(d.apply(self.params))

    def screen(self, d: Design) -> Screen:
        """Worst phase and gain margins over the screening points (cached)."""
        if d not in self._screens:
            lin = self.linearizer(d)
            pm, gm, stable = math.inf, math.inf, True
            for z, v in self.screen_points:
                try:
                    m, _ = margins_and_response(lin.linearize(z, v))
                except AnalysisError:
                    continue
                stable = stable and m.closed_loop_stable
                pm = min(pm, -math.inf if m.phase_margin_deg is None else m.phase_margin_deg)
                gm = min(gm, -math.inf if m.gain_margin_dB is None else m.gain_margin_dB)
            self._screens[d] = Screen(pm, gm, stable)
        return self._screens[d]

    def noise(self, d: Design) -> ValveNoise:
        """Noise-driven valve activity at :data:`NOISE_FRACTION` (cached); inf if unstable."""
        if d not in self._noise:
            s = self.params.sensors
            try:
                loop = self.linearizer(d).linearize(*self.noise_point)
                self._noise[d] = valve_noise(loop, s.encoder_resolution_m, s.pressure_noise_Pa)
            except (AnalysisError, ValueError):
                self._noise[d] = ValveNoise(math.inf, math.inf, math.inf)
        return self._noise[d]

    def noise_ok(self, d: Design) -> bool:
        """The noise-driven valve activity of ``d`` is within the budget."""
        n = self.noise(d)
        budget = (
            math.sqrt(2.0) * n.pressure_V if self.noise_budget_V is None else self.noise_budget_V
        )
        return n.total_V <= budget

    # ------------------------------------------------------------------ the search
    def scale_limits(self) -> tuple[float, float, float]:
        """Largest a, b, c the sampling allows (:data:`DESIGN_RATE_TS`, ...)."""
        return (
            DESIGN_RATE_TS / self.Ts / max(self.r_track),
            DESIGN_RATE_TS / self.Ts / max(self.r_obs),
            VELOCITY_RATE_TS / self.Ts,
        )

    def velocity_scale(self, a: float, b: float, guess: float | None = None) -> float:
        """The fastest velocity pole whose noise stays within the budget (bisection in log c).

        Over a factor 100 below the sampling's limit, or with ``guess`` a factor 1.5 either
        side of it (widened to the full range when the crossing lies outside).
        """
        c_max = self.scale_limits()[2]
        lo, hi = math.log(c_max) - math.log(100.0), math.log(c_max)

        def ok(x: float) -> bool:
            return self.noise_ok(self.design(a, b, math.exp(x)))

        if guess is not None:
            g = min(max(math.log(guess), lo), hi)
            glo, ghi = max(lo, g - math.log(1.5)), min(hi, g + math.log(1.5))
            if ok(glo) and not ok(ghi):
                lo, hi = glo, ghi
        if ok(hi):
            return c_max
        if not ok(lo):
            return math.exp(lo)
        for _ in range(BISECTION_STEPS):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        return math.exp(lo)

    def best_observer(self, a: float, c: float, guess: float | None = None) -> tuple[float, Screen]:
        """The observer scale b maximising the worst phase margin at (a, c).

        A scan of :data:`SCAN_POINTS` log-spaced scales over the allowed range (or, with
        ``guess``, over a bracket of a factor 2 around it), then a golden section between the
        best one's neighbours: the margin is unimodal in b where the loop is stable, and -inf
        where it is not (a slow observer makes the loop conditionally stable, then unstable).
        """
        b_lo = OBSERVER_SEPARATION * a * max(self.r_track) / min(self.r_obs)
        b_hi = self.scale_limits()[1]
        if b_lo >= b_hi:
            return b_lo, self.screen(self.design(a, b_lo, c))
        lo, hi = math.log(b_lo), math.log(b_hi)
        if guess is not None:
            g = min(max(math.log(guess), lo), hi)
            lo, hi = max(lo, g - math.log(2.0)), min(hi, g + math.log(2.0))

        def f(x: float) -> float:
            return self.screen(self.design(a, math.exp(x), c)).score

        xs = np.linspace(lo, hi, SCAN_POINTS if guess is None else 3)
        k = int(np.argmax([f(x) for x in xs]))
        left, right = xs[max(k - 1, 0)], xs[min(k + 1, xs.size - 1)]
        x = _golden_max(f, float(left), float(right), GOLDEN_STEPS) if right > left else xs[k]
        return math.exp(x), self.screen(self.design(a, math.exp(x), c))

    def front(
        self,
        c: float,
        a0: float,
        ratio: float,
        pm_range: tuple[float, float],
        a_range: tuple[float, float],
    ) -> list[tuple[float, float, Screen]]:
        """The best observer of tracking scales a0 ratio^k, slowest first: (a, b, Screen).

        From a0 the walk goes slower until the worst phase margin exceeds ``pm_range[1]`` and
        faster until it falls below ``pm_range[0]`` (or the loop becomes unstable), within
        ``a_range``: the front covers the margins asked for, no more.
        """
        pts: dict[float, tuple[float, Screen]] = {}
        for direction in (1.0 / ratio, ratio):
            a, guess = a0, None
            while a_range[0] <= a <= a_range[1]:
                if a not in pts:
                    pts[a] = self.best_observer(a, c, guess)
                b, s = pts[a]
                guess = b if s.stable else None
                if (direction < 1.0 and s.score > pm_range[1]) or (
                    direction > 1.0 and s.score < pm_range[0]
                ):
                    break
                a *= direction
        return [(a, *pts[a]) for a in sorted(pts)]


def _golden_max(f: Callable[[float], float], lo: float, hi: float, steps: int) -> float:
    """The argument of the maximum of a unimodal f on [lo, hi] (golden-section search)."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(steps):
        if f1 >= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - g * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + g * (hi - lo)
            f2 = f(x2)
    return x1 if f1 >= f2 else x2


def file_scales(params: RigParams) -> tuple[float, float, float]:
    """(a, b, c) of the parameter file's own poles."""
    c = params.controller
    return (
        float(np.min(np.abs(c.tracking_poles_per_s))),
        float(np.min(np.abs(c.observer_poles_per_s))),
        abs(c.velocity_observer_pole_per_s),
    )
