"""The noise-driven valve activity ``pamgen tune`` budgets: the linear prediction and the C loop.

For the reference rig's controller, cruising through mid-range at several speeds, prints the
RMS of the valve command's change when the pressure noise, the encoder's quantisation or both
are added (:meth:`pamgen.sim.tune_loops.ClosedLoops.ramp_noise`, the nonlinear C loop) next to
what the linearised loop's Lyapunov equation predicts
(:func:`pamgen.model.loop_noise.valve_noise`)::

    .venv/bin/python -m benchmarks.valve_noise_check
"""

from __future__ import annotations

from pamgen.core.resources import reference_params_file
from pamgen.model.loop_linear import Linearizer
from pamgen.model.loop_noise import valve_noise
from pamgen.model.param_io import load_params
from pamgen.sim.tune_loops import ClosedLoops

#: cruise speeds, m/s: 0.05 and 0.15 are whole numbers of 1 um counts per 1 ms sample
SPEEDS = (-0.1437, -0.05, 0.0437, 0.05, 0.0913, 0.1437, 0.15)


def main() -> int:
    """Print the table."""
    path = reference_params_file()
    p = load_params(path)
    loops = ClosedLoops(path, p)
    lin = Linearizer(p)
    mid = 0.5 * (p.controller.z_min_m + p.controller.z_max_m)
    q, sigma = p.sensors.encoder_resolution_m, p.sensors.pressure_noise_Pa
    print("| v [mm/s] | pressure: C loop / linear [mV] | encoder | both |")
    print("|---|---|---|---|")
    try:
        for v in SPEEDS:
            pred = valve_noise(lin.linearize(mid, v), q, sigma)
            c = [
                loops.ramp_noise(p, v, encoder=False),
                loops.ramp_noise(p, v, pressure=False),
                loops.ramp_noise(p, v),
            ]
            lin_v = (pred.pressure_V, pred.encoder_V, pred.total_V)
            cells = [f"{a * 1e3:.1f} / {b * 1e3:.1f}" for a, b in zip(c, lin_v, strict=True)]
            print(f"| {v * 1e3:+.1f} | " + " | ".join(cells) + " |")
    finally:
        loops.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
