"""The recovery table of docs/identification.md: ``data/example_rig`` identified, against its truth.

Identifies the bundled synthetic dataset with the reference rig as base (what ``pamgen identify
data/example_rig`` does) and prints every identified value's error against the dataset's
``true_params.toml``, beside the base file's own error (what the identification corrects); then
the adequacy checks passed and the pressure offset the plain area fit of eq. 13 estimates on the
data as they are, with an offset added, and with relative (gauge) pressures.  Deterministic:
the data are files, the fits have no randomness.  ``--json FILE`` writes the figures
(tools/docs_sources.py, source ``ident_example``).

Usage: ``.venv/bin/python -m benchmarks.ident_example_table [--json FILE]``
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import tempfile
import warnings
from pathlib import Path

import numpy as np
from numpy.polynomial import polynomial as npoly

from pamgen.core.resources import example_data_dir, reference_params_file
from pamgen.identify import IdentificationError, identify_dir
from pamgen.identify.area import identify_area, read_area
from pamgen.model.param_io import load_params
from pamgen.model.parameters import RigParams

#: the range the polynomials are compared over (tests/identify/test_identify.py)
Z_RANGE = (0.02, 0.305)
#: the estimate in a refusal's message (identify/area.py: check_offset)
TOLD = re.compile(r"reads ([+-]\d+\.\d+) \+- (\d+\.\d+) kPa")
#: what is added to the area file's pressures: an offset the plain fit warns about or refuses
OFFSETS_PA = {"plus_20kPa": 20e3, "plus_2kPa": 2e3}


def _poly_err(c: tuple[float, ...], c_true: tuple[float, ...]) -> float:
    z = np.linspace(*Z_RANGE, 401)
    return float(np.max(np.abs(npoly.polyval(z, c) / npoly.polyval(z, c_true) - 1)))


def errors(p: RigParams, t: RigParams) -> dict[str, float]:
    """Errors of ``p`` against the truth ``t`` (relative for A, V, c; signed elsewhere)."""
    return {
        "A_rel": _poly_err(p.muscle.area_coeffs, t.muscle.area_coeffs),
        "V_rel": _poly_err(p.muscle.volume_coeffs, t.muscle.volume_coeffs),
        "c_rel": p.valve.area_gain_m2_per_V / t.valve.area_gain_m2_per_V - 1,
        "u0_V": p.valve.zero_shift_V - t.valve.zero_shift_V,
        "h_V": p.valve.deadzone_halfwidth_V - t.valve.deadzone_halfwidth_V,
        "fc_N": p.load.coulomb_friction_N - t.load.coulomb_friction_N,
        "fv_Ns_per_m": p.load.viscous_friction_Ns_per_m - t.load.viscous_friction_Ns_per_m,
    }


def plain_offset(
    area_csv: Path, base: RigParams, truth: RigParams, add_Pa: float = 0.0, relative: bool = False
) -> tuple[float, float, str]:
    """The plain fit's offset estimate (Pa) on ``area_csv`` with its pressures changed.

    The fit uses the true friction (as tests/identify/test_identify.py does: the base file's
    would shift the estimate by a few hundred Pa).  Returns ``(estimate, standard error,
    verdict)``: ``"ok"``, ``"warned"`` or ``"refused"`` (both then read from the message).
    """
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "area.csv"
        shutil.copy(area_csv, f)
        tab = read_area(f)
        tab["p_Pa"][:] += add_Pa - (base.gas.ambient_pressure_Pa if relative else 0.0)
        fr = (truth.load.coulomb_friction_N, truth.load.viscous_friction_Ns_per_m)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                fit = identify_area(tab, base.gas, base.load, fr, Z_RANGE)
            except IdentificationError as exc:
                m = TOLD.search(str(exc))
                if m is None:
                    raise
                return float(m.group(1)) * 1e3, float(m.group(2)) * 1e3, "refused"
        verdict = "warned" if any("offset" in str(w.message) for w in caught) else "ok"
        return fit.offset_Pa, fit.offset_se_Pa, verdict


def main(argv: list[str] | None = None) -> int:
    """Print the table and the figures (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args(argv)
    data = example_data_dir()
    base, truth = load_params(reference_params_file()), load_params(data / "true_params.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ident = identify_dir(data, base)
    report: dict[str, object] = {
        "identified": errors(ident.params, truth),
        "base": errors(base, truth),
        "checks": len(ident.findings),
        "checks_passed": sum(1 for f in ident.findings if f.ok),
    }
    area = data / "area.csv"
    offsets = {"as_is": plain_offset(area, base, truth)}
    offsets |= {k: plain_offset(area, base, truth, v) for k, v in OFFSETS_PA.items()}
    offsets["relative"] = plain_offset(area, base, truth, relative=True)
    report["plain_offset"] = {
        k: {"estimate_Pa": e, "se_Pa": s, "verdict": v} for k, (e, s, v) in offsets.items()
    }
    print("quantity             identified      base")
    for k, v in report["identified"].items():
        print(f"  {k:18s} {v:+12.4g} {report['base'][k]:+12.4g}")
    print(f"adequacy checks: {report['checks_passed']} of {report['checks']} passed")
    for k, (e, s, v) in offsets.items():
        print(f"plain area fit, pressures {k}: offset {e:+.1f} +- {s:.1f} Pa ({v})")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
