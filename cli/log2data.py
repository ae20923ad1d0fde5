"""Turn the log of the generated experiments into the data directory `pamgen identify` reads.

LOG is the byte stream the experiments wrote through the HAL's log sink (a UART capture, an SD
card's file, a host file); several LOGs (a session resumed after an abort) are combined, each
experiment from the last session that completed a run of it.  Every record is checked (CRC,
sequence numbers, each run's sample count): a truncated or aborted log is an error (exit 2;
--partial uses its completed runs, with a warning), damaged or lost records are warnings naming
the run and the count (--strict: errors), and a lost sample is a row of missing cells that
`pamgen identify` drops with its own warning.  DATA_DIR gets area.csv, valve.csv, volume.csv
(each clamped fill against the vessel fill at the same voltage) and friction.csv, with the rig,
the date and the schedule in their comments, and a MANIFEST.json; it is replaced as one
transaction.
"""

from __future__ import annotations

import argparse
import sys

from pamgen.cli.options import add_params

HELP = "convert the experiments' binary log into identify's data directory"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen log2data``."""
    p.add_argument("logs", nargs="+", metavar="LOG", help="binary log file(s), in order")
    p.add_argument("--out", required=True, metavar="DATA_DIR", help="data directory (replaced)")
    add_params(p, what="the parameter file the experiments were generated from (")
    p.add_argument(
        "--date",
        default=None,
        help="date of the experiments for the comments (default: the log's file time)",
    )
    p.add_argument(
        "--partial",
        action="store_true",
        help="accept an aborted or truncated log: use its completed runs",
    )
    p.add_argument("--strict", action="store_true", help="exit 2 on any warning")
    p.add_argument(
        "--force", action="store_true", help="replace files of --out even if they were edited since"
    )


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen log2data``."""
    # here, not at the top: the reader loads NumPy, which --help does not need
    from pamgen.identify.exp_log import LogError
    from pamgen.identify.log2data import log_to_data

    try:
        data = log_to_data(
            args.logs, args.out, args.params, args.date, args.partial, args.strict, args.force
        )
    except LogError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for name, n in data.rows.items():
        print(f"{name:14s} {n} rows")
    print(
        f"wrote {args.out} (rig {data.rig}, schedule {data.schedule})"
        + (f"; {len(data.notes)} warning(s)" if data.notes else "")
    )
    return 0
