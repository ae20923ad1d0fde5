"""The report's effects table and residual plots (issue 16).

The estimated effects with their standard errors, each labelled physical or effective, and the
residuals the adequacy checks bin.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.figure_io import bare_figure, save_png
from pamgen.core.resources import logical_name
from pamgen.identify.area_effects import EFFECT_SIGNIFICANCE
from pamgen.identify.checks import valve_model_flow
from pamgen.identify.pipeline import Identification

#: at most this many points per scatter plot (evenly thinned)
_MAX_POINTS = 4000
#: resolution of the figure, dots per inch
DPI = 150


def _thin(n: int) -> slice:
    return slice(None, None, max(1, n // _MAX_POINTS))


def effects_dict(ident: Identification) -> dict[str, Any]:
    """The estimated effects with their standard errors and how to read each value.

    Parameters
    ----------
    ident : Identification
        The identification.

    Returns
    -------
    dict
        key -> ``{"value", "stderr", "kind", "note"}``; ``kind`` is ``"physical"`` or
        ``"effective"`` (a value that stands in for an effect the controller's model lacks).
    """
    e, vv, fr = ident.effects, ident.valve, ident.friction
    out: dict[str, Any] = {}
    if e is not None:
        for key, se_key, unit, note in (
            ("pressure_offset_Pa", "offset_Pa", "Pa", "removed from every pressure reading"),
            ("hysteresis_fraction", "hysteresis", "1", "removed from A(z) and f_c"),
            (
                "ramp_coulomb_friction_N",
                "coulomb_N",
                "N",
                "f_c of the slow ramps (a cross-check of the moves' f_c)",
            ),
        ):
            val = {"offset_Pa": e.offset_Pa, "hysteresis": e.hysteresis, "coulomb_N": e.coulomb_N}[
                se_key
            ]
            se = e.stderr.get(se_key)
            out[key] = {
                "value": val,
                "stderr": se,
                "unit": unit,
                "significant": bool(se is not None and abs(val) > EFFECT_SIGNIFICANCE * se),
                "kind": "physical",
                "note": f"slow ramps' force balance: {note}",
            }
    if vv.flow == "iso6358" and vv.iso is not None:
        out["valve_flow"] = {"value": "iso6358", "kind": "physical", "note": "chosen by the data"}
        out["valve_critical_ratio"] = {
            "value": vv.iso.critical_ratio,
            "stderr": vv.iso.stderr["critical_ratio"],
            "unit": "1",
            "kind": "physical",
        }
        out["valve_sonic_conductance_m3_per_sPa_per_V"] = {
            "value": vv.iso.conductance_m3_per_sPa_per_V,
            "stderr": vv.iso.stderr["conductance_m3_per_sPa_per_V"],
            "unit": "m^3/(s Pa V)",
            "kind": "physical",
        }
        out["valve.area_gain_m2_per_V"] = {
            "value": vv.area_gain_m2_per_V,
            "unit": "m^2/V",
            "kind": "effective",
            "note": "choked-equivalent Saint-Venant gain of the ISO valve (the controller's "
            "valve model is Saint-Venant)",
        }
    else:
        out["valve_flow"] = {"value": "saint-venant", "kind": "physical", "note": "chosen"}
    if fr is not None and e is not None and "coulomb" in fr.identified:
        eff = any("f_c is effective" in n for n in ident.notes)
        out["load.coulomb_friction_N"] = {
            "value": fr.coulomb_N,
            "kind": "effective" if eff else "physical",
            "note": "the cruising moves' f_c"
            + ("; differs from the ramps' (speed-dependent friction)" if eff else ""),
        }
    return out


def plot_residuals(ident: Identification, path: Path) -> None:
    """Write ``residuals.png``: what the adequacy checks bin.

    Force residual over the force held against z, p - p0 and load (per direction); valve flow
    residual over the run's mean flow against the pressure ratio.

    Parameters
    ----------
    ident : Identification
        The identification.
    path : Path
        PNG to write.
    """
    e, smp = ident.effects, ident.samples
    # fixed margins (pamgen.core.figure_io): room for each panel's labels and the title
    fig = bare_figure(
        10.0, 7.0, left=0.8, right=0.2, top=0.5, bottom=0.55, hspace=0.28, wspace=0.26
    )
    ax = fig.subplots(2, 2)
    fig.suptitle(f"residuals of the fits: {logical_name(ident.data_dir)}")
    if e is not None and smp is not None:
        rel = 100.0 * e.residual_N / e.held_N
        s = _thin(rel.size)
        for d, col, lab in ((1, "tab:red", "up"), (-1, "tab:blue", "down")):
            sel = smp.s[s] == d
            ax[0, 0].plot(smp.z[s][sel], rel[s][sel], ".", ms=1, color=col, label=lab)
            ax[0, 1].plot(smp.P[s][sel] * 1e-5, rel[s][sel], ".", ms=1, color=col, label=lab)
            ax[1, 0].plot(smp.m[s][sel] + 2.0 * d, rel[s][sel], ".", ms=1, color=col, label=lab)
        ax[0, 0].set_xlabel("z [m]")
        ax[0, 1].set_xlabel("p - p0 [bar]")
        ax[1, 0].set_xlabel("load [kg] (up +2, down -2)")
        for a in (ax[0, 0], ax[0, 1], ax[1, 0]):
            a.set_ylabel("force residual [% of held]")
            a.legend(markerscale=8)
    vv = ident.valve
    gas = ident.base.gas
    for r in vv.runs:
        if not r.direction:
            continue
        fit = valve_model_flow(vv, gas, r.p_Pa, np.full(r.p_Pa.size, r.U_V))
        ratio = (
            r.p_Pa / gas.supply_pressure_Pa if r.direction > 0 else gas.ambient_pressure_Pa / r.p_Pa
        )
        scale = np.mean(np.abs(r.mdot_kg_per_s)) or 1.0
        ax[1, 1].plot(ratio, 100 * (r.mdot_kg_per_s - fit) / scale, ".", ms=1)
    ax[1, 1].set_xlabel("pressure ratio downstream/upstream")
    ax[1, 1].set_ylabel(f"flow residual [% of run mean] ({vv.flow})")
    for a in ax.ravel():
        a.grid(True, alpha=0.3)
    save_png(fig, path, DPI)
