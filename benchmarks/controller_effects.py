"""The controller using the identified effects, in closed loop with the independent plant.

The true rig of ``data/imperfect_rig`` (``true_params.toml``) runs the paper's fig5 move in
the independent plant :mod:`pamgen.sim.rig` with the dataset's effects (3 % hysteresis, +5 kPa
sensor offset, ISO 6358 flow with b = 0.3, or each alone).  Two controllers are generated
from the same true rig: *neutral* (offset 0, hysteresis 0, Saint-Venant: what the controller
did before it used the effects) and *with effects* (the true effect values in the parameter
file).  Prints static, RMS and maximum dynamic errors for each load and effect set.

``--effects NAME ...`` runs some of :data:`EFFECT_SETS` only; ``--json FILE`` writes, per effect
set, load and controller, the median, least and largest of each metric over the seeds
(tools/docs_sources.py, source ``controller_effects``).

Usage: ``.venv/bin/python -m benchmarks.controller_effects [--mass 50 90] [--seeds 8]
[--effects NAME ...] [--json FILE]``
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from pamgen.core.resources import example_data_dir
from pamgen.model.param_io import load_params
from pamgen.model.param_write import dump_params

#: the imperfect dataset's effects (data/imperfect_rig/README.md)
ALPHA, DELTA_M, OFFSET_PA, B_ISO = 0.03, 5.0e-4, 5000.0, 0.3

EFFECT_SETS: dict[str, dict[str, Any]] = {
    "hysteresis 3 %": {"hysteresis_fraction": ALPHA},
    "offset +5 kPa": {"sensor_offset_Pa": OFFSET_PA},
    "ISO 6358 b = 0.3": {"flow": "iso6358", "critical_ratio": B_ISO},
    "all three": {
        "hysteresis_fraction": ALPHA,
        "sensor_offset_Pa": OFFSET_PA,
        "flow": "iso6358",
        "critical_ratio": B_ISO,
    },
}


def controller_changes(effects: dict[str, Any]) -> dict[str, float]:
    """Parameter-file changes that tell the controller about ``effects`` (true values)."""
    out: dict[str, float] = {}
    if "hysteresis_fraction" in effects:
        out["muscle__hysteresis_fraction"] = effects["hysteresis_fraction"]
        out["muscle__hysteresis_length_m"] = DELTA_M
    if "sensor_offset_Pa" in effects:
        out["sensors__pressure_offset_Pa"] = effects["sensor_offset_Pa"]
    if effects.get("flow") == "iso6358":
        out["valve__flow_law"] = 1
        out["valve__critical_ratio"] = effects["critical_ratio"]
    return out


def run_pair(
    effects: dict[str, Any], mass_kg: float, seed: int, tmp: Path, template: str = "fig5"
) -> dict[str, dict[str, float]]:
    """Metrics of the neutral and the effect-aware controller against the same plant.

    Parameters
    ----------
    effects : dict
        Keyword arguments of :class:`pamgen.identify.simulated_data.Imperfections`.
    mass_kg : float
        Moving mass of the plant and of both controllers, kg.
    seed : int
        Pressure-noise seed.
    tmp : Path
        Directory for the parameter files.
    template : str
        Scenario whose move is run.

    Returns
    -------
    dict
        ``{"neutral": metrics, "effects": metrics}`` (:func:`pamgen.sim.report.metrics`).
    """
    from pamgen.identify.reidentify import two_rig_scenario
    from pamgen.identify.simulated_data import Imperfections, truth_vector
    from pamgen.sim.report import metrics
    from pamgen.sim.rig_loop import LoopRunner, pressure_noise

    true_rig = load_params(example_data_dir("imperfect_rig") / "true_params.toml")
    base = true_rig.replace(load__mass_kg=mass_kg)
    truth = tmp / f"truth_{mass_kg:g}.toml"
    truth.write_text(dump_params(base, "true rig"))
    rig = truth_vector(truth, Imperfections(**effects))
    out: dict[str, dict[str, float]] = {}
    for tag, prm in (("neutral", base), ("effects", base.replace(**controller_changes(effects)))):
        ctrl = tmp / f"ctrl_{tag}_{mass_kg:g}_{abs(hash(str(effects)))}.toml"
        ctrl.write_text(dump_params(prm, tag))
        sc = two_rig_scenario(template, truth, ctrl, name=f"{template}_{tag}")
        runner = LoopRunner.for_scenario(sc)
        res = runner.run(rig, pressure_noise(sc.n_steps, 200.0, seed))
        out[tag] = metrics(res, runner.sample_period_s, sc.duration_s)
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the table (and write it with ``--json``)."""
    ap = argparse.ArgumentParser()
    ap.add_argument("--mass", type=float, nargs="+", default=[50.0, 90.0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--effects", nargs="+", choices=list(EFFECT_SETS), default=list(EFFECT_SETS))
    ap.add_argument("--json", type=Path, help="write the table here")
    args = ap.parse_args(argv)
    keys = (("static_error_m", 1e6), ("rms_error_m", 1e6), ("max_dynamic_error_m", 1e6))
    print("| effect in the plant | load | controller | static (um) | RMS (um) | max dynamic (um) |")
    print("|---|---|---|---|---|---|")
    report: dict[str, dict[str, dict[str, dict[str, dict[str, float]]]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.effects:
            eff = EFFECT_SETS[name]
            for m in args.mass:
                runs = [run_pair(eff, m, s, Path(tmp)) for s in range(1, args.seeds + 1)]
                for tag in ("neutral", "effects"):
                    cells = [f"{np.median([r[tag][k] for r in runs]) * f:.3g}" for k, f in keys]
                    print(f"| {name} | {m:g} kg | {tag} | " + " | ".join(cells) + " |")
                    report.setdefault(name, {}).setdefault(f"{m:g}", {})[tag] = {
                        k: {
                            "median": float(np.median([r[tag][k] for r in runs])),
                            "min": float(np.min([r[tag][k] for r in runs])),
                            "max": float(np.max([r[tag][k] for r in runs])),
                        }
                        for k, _ in keys
                    }
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
