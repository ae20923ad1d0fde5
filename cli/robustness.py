"""Run the nominal controller against N truth plants drawn around a scenario's rig.

Each plant is the independent truth plant (pamgen.sim.rig) of SCENARIO with its structural effects
(and those of --spread), mass, A(z), V(z), valve gain, both frictions and the dead zone each
multiplied by 1 + U(-s, s) (s = 10 % unless --spread says otherwise), and its own noise seed.
The controller is the scenario's.  The generated C loop runs in a process pool.  Writes into
--out: summary.json, plants.csv, histogram.png, worst_dynamic.png, worst_static.png and, for
every plant that failed the bounds, failing/<name>.toml, which `pamgen simulate` replays.

A --spread file (TOML):

    [spread]                 # half-widths s of the relative draws, each in [0, 1)
    mass = 0.10              # also area, volume, valve_gain, coulomb, viscous, deadzone
    [truth.hysteresis]       # optional: effects added to every plant (scenario schema)
    fraction = 0.03
"""

from __future__ import annotations

import argparse
import os

from pamgen.sim.defaults import DEFAULT_BOUNDS  # light: the heavy modules load in run()

HELP = "robustness: the nominal controller against N drawn truth plants (C loop, process pool)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen robustness``."""
    p.add_argument("scenario", metavar="SCENARIO", help="scenario name or TOML file")
    p.add_argument("--n", type=int, default=100, metavar="N", help="number of plants (100)")
    p.add_argument("--spread", metavar="FILE", help="spread TOML (default: 10 %% on every factor)")
    p.add_argument(
        "--workers", type=int, default=None, metavar="W", help="processes (default: all cores)"
    )
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the draws (0)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--max-dynamic",
        type=float,
        default=DEFAULT_BOUNDS["dynamic_m"],
        metavar="M",
        help=f"pass bound on the dynamic error, m ({DEFAULT_BOUNDS['dynamic_m']:g})",
    )
    p.add_argument(
        "--max-static",
        type=float,
        default=DEFAULT_BOUNDS["static_m"],
        metavar="M",
        help=f"pass bound on the static error, m ({DEFAULT_BOUNDS['static_m']:g})",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a dask.distributed scheduler (e.g. tcp://host:8786; extra pamgen[dist])",
    )


def format_summary(s: dict[str, object]) -> str:
    """The printed summary."""

    def st(group: str, key: str, f: float) -> str:
        e = s["errors"][group][key]  # type: ignore[index]
        if e["median"] is None:
            return "-"
        return f"{e['median'] * f:.4g} / {e['p95'] * f:.4g} / {e['max'] * f:.4g}"

    pf = s["pass_fraction_feasible"]
    lines = [
        f"{s['scenario']}: {s['n']} plants (draw seed {s['seed']}), {s['workers']} workers, "
        f"{s['wall_s']:.1f} s wall ({s['plants_per_s']:.1f} plants/s), "
        f"{s['cpu_s']:.1f} s CPU in the workers",
        f"  bounds: dynamic <= {s['bounds']['dynamic_m'] * 1e3:g} mm, "  # type: ignore[index]
        f"static <= {s['bounds']['static_m'] * 1e6:g} um",  # type: ignore[index]
        f"  pass: {100 * s['pass_fraction']:.1f} % of all, "  # type: ignore[operator]
        + (f"{100 * pf:.1f} % inside the envelope" if pf is not None else "none inside")
        + f"; outside the envelope {s['infeasible']}; diverged {s['diverged']} "
        f"(inside {s['diverged_feasible']}; left the domain {s['left_domain']}); "
        f"supervision alarms {s['alarmed']}",
        "  envelope, classed without the runs (plants, pass): "
        + "; ".join(
            f"{name} {c['plants']}"  # type: ignore[index]
            + (f" ({100 * c['pass_fraction']:.1f} %)" if c["pass_fraction"] is not None else "")  # type: ignore[index]
            for name, c in s["envelope_classes"].items()  # type: ignore[union-attr]
        ),
        "  pass where the supply holds (all but beyond the supply): "
        + (
            f"{100 * s['pass_fraction_supply_holds']:.1f} %"  # type: ignore[operator]
            if s["pass_fraction_supply_holds"] is not None
            else "-"
        ),
        "  median / p95 / max            all plants                inside the envelope",
    ]
    for key, label, f, unit in (
        ("dynamic_m", "dynamic", 1e3, "mm"),
        ("whole_run_m", "whole-run", 1e3, "mm"),
        ("static_m", "static (last 1 s)", 1e6, "um"),
    ):
        head = f"{label} [{unit}]"
        lines.append(f"  {head:22s} {st('all', key, f):>26s} {st('feasible', key, f):>26s}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen robustness``."""
    # the command's library loads here, in run(), not at import: `pamgen --help` imports
    # every subcommand module and must not load NumPy, CasADi or Matplotlib
    from pamgen.sim.robustness import load_spread, run_robustness
    from pamgen.sim.robustness_report import write_outputs

    spread = load_spread(args.spread) if args.spread else None
    res = run_robustness(
        args.scenario,
        args.n,
        spread=spread,
        workers=args.workers if args.workers is not None else (os.cpu_count() or 1),
        seed=args.seed,
        bounds={"dynamic_m": args.max_dynamic, "static_m": args.max_static},
        progress=not args.quiet,
        scheduler=args.scheduler,
    )
    summary = write_outputs(res, args.out)
    print(format_summary(summary))
    print(f"wrote {args.out} ({summary['failing_files']} failing plant files)")
    return 0
