"""Rules that relate the controller's pressure limit to the supply.

``controller.pressure_max_Pa`` below the supply (less its stated margin,
:data:`pamgen.model.parameters.SUPPLY_MARGIN_PA`) is a limit the controller sets itself: a move
or a load the supply could hold is then refused by the controller's own setting.  Far below,
and so low that the stated load is no longer held over the whole operating range although the
supply would hold it, the file gets a warning naming the stroke it gives up.  (A limit kept
below the supply on purpose, as headroom, costs nothing asked while the load is held up to
z_max.)
"""

from __future__ import annotations

from typing import Any

from numpy.polynomial import polynomial as npoly

from pamgen.model.param_rules.base import WARNING, _operating_range, _rule, _UnavailableError
from pamgen.model.parameters import SUPPLY_MARGIN_PA

#: pressure_max is "far below" the supply when it gives up more than this share of the usable
#: pressure span (supply less its margin, above ambient)
FAR_BELOW_SHARE = 0.03
#: the stroke is searched up to this many operating ranges beyond z_max (A(z) is identified on
#: the range: a little beyond it, not far)
BEYOND_RANGE = 0.5


def _held_up_to(p: Any, p_abs: float, lo: float, hi: float) -> float | None:
    """Highest z in [lo, hi] at which (p_abs - p0) A(z) holds the weight (A decreasing)."""
    w = p.load.mass_kg * p.load.gravity_m_per_s2
    dp = p_abs - p.gas.ambient_pressure_Pa
    if not (w > 0 and dp > 0):
        raise _UnavailableError("load/pressures")

    def holds(z: float) -> bool:
        return dp * float(npoly.polyval(z, p.muscle.area_coeffs)) >= w

    if not holds(lo):
        return None
    if holds(hi):
        return hi
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if holds(mid) else (lo, mid)
    return lo


@_rule(
    "controller.pressure_max_Pa",
    f"should not lie far below the supply: more than {100 * FAR_BELOW_SHARE:g} % of the usable "
    f"span below gas.supply_pressure_Pa - {SUPPLY_MARGIN_PA:g} Pa (the default) and not "
    "holding the load up to controller.z_max_m gives up stroke and load the supply could hold",
    WARNING,
)
def _pmax_far_below_supply(p: Any) -> str | None:
    c, g = p.controller, p.gas
    top = g.supply_pressure_Pa - SUPPLY_MARGIN_PA
    span = top - g.ambient_pressure_Pa
    if not (span > 0 and c.pressure_max_Pa < top - FAR_BELOW_SHARE * span):
        return None
    lo, hi = _operating_range(p)
    far = hi + BEYOND_RANGE * (hi - lo)
    z_own = _held_up_to(p, c.pressure_max_Pa, lo, far)
    z_top = _held_up_to(p, top, lo, far)
    a_hi = float(npoly.polyval(hi, p.muscle.area_coeffs))
    m_own = (c.pressure_max_Pa - g.ambient_pressure_Pa) * a_hi / p.load.gravity_m_per_s2
    m_top = span * a_hi / p.load.gravity_m_per_s2
    bar = 1.0e-5
    head = (
        f"{(c.pressure_max_Pa - g.ambient_pressure_Pa) * bar:.3g} bar (gauge) is "
        f"{(top - c.pressure_max_Pa) * bar:.3g} bar below the supply less its margin "
        f"({span * bar:.3g} bar)"
    )
    if z_top is None:
        return f"{head}; the supply does not hold {p.load.mass_kg:g} kg at z_min either"
    if z_own is not None and z_own >= hi:
        return None  # the stated load is held over the whole operating range: nothing asked lost
    stroke = z_top - (z_own if z_own is not None else lo)
    own = f"up to z = {z_own:.4f} m" if z_own is not None else "nowhere"
    return (
        f"{head}: it holds {p.load.mass_kg:g} kg {own}, the supply up to z = {z_top:.4f} m "
        f"({1e3 * stroke:.3g} mm of stroke given up), and at z_max {m_own:.4g} kg instead of "
        f"{m_top:.4g} kg"
    )
