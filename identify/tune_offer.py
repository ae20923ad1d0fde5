"""What ``pamgen reidentify`` offers when the identified rig breaks the margin bounds: ``tune``.

The identified rig keeps the base file's poles; a rig whose loop then breaks a margin bound is
generated all the same (with the bounds only warned about) and the margins stage says so.
:func:`tune_offer` runs ``pamgen tune``'s choice (:func:`pamgen.sim.tune.tune`) on the identified
file, with the sources reidentify generated, and :func:`offer_lines` names the command and the
margins it reaches, for the summary and the warning on stderr.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pamgen.sim.tune import TuneError, tune


def tune_offer(params_path: Path, generated: Path) -> dict[str, Any]:
    """The design ``pamgen tune`` would choose for the identified rig.

    Parameters
    ----------
    params_path : Path
        The identified parameter file.
    generated : Path
        The C generated from it.

    Returns
    -------
    dict
        ``phase_margin_deg``, ``gain_margin_dB``, ``bandwidth_rad_per_s``, ``tracking``,
        ``observer``, ``velocity`` (the poles, 1/s), ``aim_reached``; or ``error`` (why no
        design passes).
    """
    try:
        res = tune(params_path, generated=generated)
    except TuneError as exc:
        return {"error": str(exc)}
    c = res.chosen
    return {
        "phase_margin_deg": c.margin("phase_margin_deg"),
        "gain_margin_dB": c.margin("gain_margin_dB"),
        "bandwidth_rad_per_s": c.bandwidth_rad_per_s,
        "tracking": list(c.design.tracking),
        "observer": list(c.design.observer),
        "velocity": c.design.velocity,
        "aim_reached": res.aim_reached,
    }


def offer_lines(offer: dict[str, Any], params_name: str) -> list[str]:
    """The offer in words: the command and what it reaches (or why it finds nothing)."""
    cmd = f"`pamgen tune {params_name} --out TUNED.toml`"
    if "error" in offer:
        return [f"{cmd} finds no pole set that passes: {offer['error']}"]
    return [
        f"{cmd} reaches a phase margin of {offer['phase_margin_deg']:.1f} deg and a gain margin "
        f"of {offer['gain_margin_dB']:.1f} dB at every operating point, with tracking poles "
        f"{offer['tracking']}, observer poles {offer['observer']} and velocity-estimator pole "
        f"{offer['velocity']:g} 1/s (tracking bandwidth {offer['bandwidth_rad_per_s']:.1f} rad/s)."
    ]
