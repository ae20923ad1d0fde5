"""Copy out the firmware skeleton: HAL, fixed-rate loop with the start-up, ports, build files.

Writes into --out the hand-written firmware of the repository (hal/, app/, port/posix,
port/cortex_m4) with a Makefile, a CMakeLists.txt, a Cortex-M4F toolchain file and a README;
build it together with a generated controller: `pamgen generate --out DIR/controller`, then
`make -C DIR run` (host) or `make -C DIR run-m4` (QEMU). Files in the way that pamgen did not
write, or that were edited since, stop the command (--force replaces them); the controller
directory is never touched.
"""

from __future__ import annotations

import argparse

from pamgen.cli.options import c_prefix

HELP = "copy out the firmware skeleton (HAL, loop with the start-up, ports, Makefile, CMake)"
EPILOG = (
    "then: pamgen generate --params RIG.toml --out DIR/controller\n"
    "      make -C DIR run       (host: the example from power-on)\n"
    "      make -C DIR run-m4    (Cortex-M4F on QEMU mps2-an386)"
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Register the options of ``pamgen firmware``."""
    p.add_argument("--out", required=True, metavar="DIR", help="the firmware's directory")
    p.add_argument(
        "--prefix",
        default="pam",
        type=c_prefix,
        help="C prefix of the controller it is built with (pamgen generate --prefix; default pam)",
    )
    p.add_argument(
        "--controller",
        default="controller",
        metavar="NAME",
        help="directory of the generated controller inside --out (default: controller)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace skeleton files in --out that pamgen did not write as they are (edited "
        "copies); other files are never touched",
    )


def run(args: argparse.Namespace) -> int:
    """Execute ``pamgen firmware``."""
    # here, not at the top: the skeleton's rendering loads Jinja2 and the code generator's
    # naming (CasADi), which --help does not need
    from pamgen.firmware_c.skeleton import write_firmware

    digests = write_firmware(args.out, args.prefix, args.controller, args.force)
    print(f"wrote the firmware skeleton ({len(digests)} files) to {args.out}")
    print(f"next: pamgen generate --params RIG.toml --out {args.out}/{args.controller}")
    return 0
