"""Golden vectors: Python writes inputs and expected outputs; a pure-C runner checks the step.

Format (text, one record per line, numbers in %.17g, '#' starts a comment line):

    pamgen-golden 1
    columns valve_V <the state fields of pamgen.model.signals.STATE>
    n_steps N
    tol_double REL ABS_1 .. ABS_6          tolerance |c - e| <= REL |e| + ABS_col
    tol_float  REL ABS_1 .. ABS_6
    init  z p zd zd1 zd2 zd3  s1 .. sN     first measurement/reference, expected init state
    step  z p zd zd1 zd2 zd3  u status s1 .. sN     (N lines)

The vectors are for the generated default parameters and gains (pam_default_params/gains).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pamgen.model import signals as sg
from tests.sil_support import (
    EPS_F,
    REL_D,
    float_perturbed_replay,
    float_trajectory_tolerance,
    recorded_trajectory,
    scale_of,
)

COLUMNS = ("valve_V", *(s.name for s in sg.STATE))


def write_golden(path: Path) -> Path:
    tr = recorded_trajectory()
    expected = np.column_stack([tr.voltage, tr.state])
    uq, sq = float_perturbed_replay()
    tol_f = float_trajectory_tolerance(expected, np.column_stack([uq, sq]))[0]
    tol_d = REL_D * scale_of(expected)
    # init state: rho_force cancels two ~900 N terms (tests/test_sil_step.py)
    tol_f = np.maximum(tol_f, 64 * EPS_F * 1000.0 * (np.arange(len(COLUMNS)) == 2))

    def fmt(a):
        return " ".join(f"{float(x):.17g}" for x in np.atleast_1d(a))

    lines = [
        "pamgen-golden 1",
        "columns " + " ".join(COLUMNS),
        f"n_steps {len(tr.meas)}",
        f"tol_double {fmt(REL_D)} {fmt(tol_d)}",
        f"tol_float 0 {fmt(tol_f)}",
        f"init {fmt(tr.meas[0])} {fmt(tr.ref[0])} {fmt(tr.state0)}",
    ]
    for k in range(len(tr.meas)):
        lines.append(
            f"step {fmt(tr.meas[k])} {fmt(tr.ref[k])} {fmt(tr.voltage[k])} "
            f"{int(tr.status[k])} {fmt(tr.state[k])}"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    import sys

    print(write_golden(Path(sys.argv[1])))
