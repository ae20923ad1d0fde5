"""Print the controller gains derived analytically from a rig parameter file.

K = [K1, K2, K3] (state feedback on [F_m, z, zdot], eq. 27), V = [V0..V3] (feed-forward,
eq. 34/37), H = [H2, H4] (reduced-order observer, eq. 33), the exactly discretised observer
matrices obs_phi and obs_gamma (2x2, gamma columns u and zdot) and the velocity-estimator gain.
"""

from __future__ import annotations

import argparse
import json

from pamgen.cli.options import add_params
from pamgen.core.progress import Progress

HELP = "print the analytically derived gains"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen gains``."""
    add_params(p)
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text")


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen gains``."""
    # here, not at the top: the gains load NumPy, SymPy and CasADi, which --help does not need
    from pamgen.model.gain_checks import gains_report
    from pamgen.model.gains import GAIN_FIELDS

    with Progress("gains", 2, args.quiet) as bar:
        rep = gains_report(args.params, bar.step)

    if args.json:
        print(json.dumps(rep, indent=2, allow_nan=False))  # checked_gains: all finite
        return 0
    for f in GAIN_FIELDS:
        vals = rep[f.name]
        print(f"{f.name:10s} {json.dumps(vals)}   [{f.unit}]  {f.doc}")
    print(
        f"{'poles':10s} {rep['poles']}  observer {rep['observer_poles']}  "
        f"velocity {rep['velocity_observer_pole']}  [1/s]"
    )
    sup = rep["supervision"]
    print(
        f"{'supervision':10s} pressure threshold h {sup['h_Pa']:.4g} Pa (residual noise "
        f"{sup['sigma_d_Pa']:.4g} Pa, false alarm {sup['p_side']:.3g} per sample and side), "
        f"drift allowance {sup['drift_Pa']:.4g} Pa/sample, bridges {sup['p_bridge_n']:.0f} "
        f"(pressure) and {sup['z_bridge_n']:.0f} (encoder) samples; encoder gate "
        f"{sup['z_gate_m'] * 1e6:.4g} um, frozen above {sup['frozen_m'] * 1e6:.4g} um per sample"
    )
    return 0
