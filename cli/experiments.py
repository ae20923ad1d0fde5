"""Generate the rig's identification experiments as C99: a fixed-rate program and its log.

Writes <prefix>_experiments.h and .c (the program of the experiments of section 3 of the paper,
in a fixed order: the closed-vessel valve runs, the clamped-volume fills, the slow ramps at
every load, the constant-velocity friction moves; its interpreter, driven through the firmware
HAL at the loop rate), schedule.toml (every key of the experiment file resolved), program.md
(every step; the logging rates against the link) and MANIFEST.json into --out, replaced as one
transaction like `pamgen generate`'s output.  The experiment file (docs/experiments.md) is
optional: every key not given is derived from the parameter file.  The friction moves use the
controller `pamgen generate` writes for the same parameter file; build both together.
"""

from __future__ import annotations

import argparse

from pamgen.cli.options import add_params, c_prefix

HELP = "generate the identification experiments (C99 sequencer, log format) for a parameter file"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen experiments``."""
    add_params(p)
    p.add_argument(
        "--experiments",
        metavar="FILE",
        default=None,
        help="experiment file (TOML, docs/experiments.md; default: every key derived)",
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (replaced)")
    p.add_argument(
        "--prefix",
        default="pam",
        type=c_prefix,
        help="C prefix, the controller's (default: pam)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace generated files of --out even if they were edited since",
    )


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen experiments``."""
    # here, not at the top: generation loads CasADi, which --help does not need
    from pamgen.codegen.experiments import write_experiments
    from pamgen.model.experiment_file import EXPERIMENTS

    sched, program = write_experiments(
        args.params, args.experiments, args.out, args.prefix, args.force
    )
    runs = {e: sum(1 for s in program if s.experiment == e and s.run) for e in EXPERIMENTS}
    asks = sum(1 for s in program if s.op == "operator")
    print(
        f"wrote {args.out}: {len(program)} steps, "
        + ", ".join(f"{e} {n} runs" for e, n in runs.items() if n)
        + f", {asks} operator steps"
    )
    print(f"schedule SHA-256 {sched.digest()[:16]} (see {args.out}/program.md)")
    return 0
