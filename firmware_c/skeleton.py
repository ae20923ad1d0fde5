"""``pamgen firmware``: the firmware skeleton a user copies out and builds with a controller.

The skeleton is the repository's hand-written firmware (this package's C: the HAL, the
fixed-rate loop with the start-up sequence, the example application, the POSIX and
Cortex-M4F ports) plus a Makefile, a CMakeLists.txt, a CMake toolchain file and a README
rendered from ``firmware_c/skeleton/``; ``pam_``/``PAM_`` become the prefix of the run, as in
the generated runtime (:func:`pamgen.codegen.runtime_c.prefixed`).  It is built together with
the directory of ``pamgen generate --out DIR/controller``, which this command never touches.

**Nothing is lost.** The skeleton is a starting point the user edits, so ``DIR`` is not
replaced as a whole: each file is written atomically (:func:`pamgen.core.files.write_atomic`),
``FIRMWARE.json`` records what was written (path -> SHA-256), and a file that is in the way
and not pamgen's (written by the user, or edited since) stops the command before anything is
written, unless ``--force`` (which replaces those files of the skeleton, never others).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from importlib import metadata, resources
from pathlib import Path

import jinja2

from pamgen.codegen.api_version import api_version_string
from pamgen.codegen.cflags import STRICT_FLAGS, WARNING_FLAGS
from pamgen.codegen.kernels import Naming
from pamgen.codegen.outdir import OutputError
from pamgen.codegen.runtime_c import prefixed
from pamgen.core.files import write_atomic

#: the record of what ``pamgen firmware`` wrote into its output
MANIFEST = "FIRMWARE.json"
GENERATOR = "pamgen firmware"
#: the firmware executable's name (``pamfw``, as in the repository)
EXE = "pamfw"
#: the Cortex-M4F's flags (docs/embedded.md; firmware_c/embedded.mk)
M4_ARCH = "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard"
QEMU_ARGS = "-M mps2-an386 -nographic -icount shift=0,sleep=off"


@dataclass(frozen=True)
class SkeletonFile:
    """One file of the skeleton: where it comes from and what it is."""

    path: str
    doc: str
    template: str | None = None
    """Template under ``firmware_c/skeleton`` (None: the file of this package at ``path``)."""


FILES: tuple[SkeletonFile, ...] = (
    SkeletonFile(
        "hal/hal.h", "the hardware abstraction: encoder, pressure, valve, brake, time base"
    ),
    SkeletonFile("hal/hal_sim.h", "the simulated rig behind hal.h (replace by your board)"),
    SkeletonFile("hal/hal_sim.c", "the simulated rig: the generated truth plant, brake, end stop"),
    SkeletonFile("app/loop.h", "the fixed-rate loop: start-up sequence, then the controller"),
    SkeletonFile("app/loop.c", "the fixed-rate loop's implementation"),
    SkeletonFile("app/fig5.h", "the example move (the paper's Fig. 5)"),
    SkeletonFile("app/fig5_main.c", "the example application (`--startup`: from power-on)"),
    SkeletonFile("port/posix/timebase.c", "host time base: absolute-deadline clock_nanosleep loop"),
    SkeletonFile("port/cortex_m4/cm4.h", "the Cortex-M4 system registers the port uses"),
    SkeletonFile("port/cortex_m4/startup.S", "vector table, FPU on, .data/.bss, reset handler"),
    SkeletonFile("port/cortex_m4/crt.c", "C runtime: semihosting stdio, argv, exit"),
    SkeletonFile("port/cortex_m4/systick.c", "Cortex-M4F time base: the SysTick interrupt"),
    SkeletonFile("port/cortex_m4/mps2_an386.ld", "linker script of the MPS2 AN386 (QEMU)"),
    SkeletonFile(
        "Makefile", "host and Cortex-M4F builds, `make run`, `make run-m4`", "Makefile.jinja"
    ),
    SkeletonFile("CMakeLists.txt", "the same builds with CMake", "CMakeLists.txt.jinja"),
    SkeletonFile(
        "cmake/arm-none-eabi.cmake",
        "CMake toolchain file of the Cortex-M4F",
        "arm-none-eabi.cmake.jinja",
    ),
    SkeletonFile("README.md", "this overview", "README.md.jinja"),
)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def render_skeleton(prefix: str = "pam", controller: str = "controller") -> dict[str, bytes]:
    """Every file of the skeleton, in memory.

    Parameters
    ----------
    prefix : str
        C prefix of the generated controller it is built with.
    controller : str
        The controller directory, relative to the firmware's.

    Returns
    -------
    dict
        Relative path to contents.
    """
    nm = Naming(prefix)
    src = resources.files("pamgen.firmware_c")
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("pamgen.firmware_c", "skeleton"),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    ctx = {
        "p": nm.p,
        "P": nm.P,
        "exe": EXE,
        "controller": controller,
        "version": metadata.version("pamgen"),
        "api_version": api_version_string(),
        "strict": " ".join(STRICT_FLAGS),
        "warnings": WARNING_FLAGS,
        "m4_arch": M4_ARCH,
        "qemu_args": QEMU_ARGS,
        "files": FILES,
    }
    out: dict[str, bytes] = {}
    for f in FILES:
        if f.template is None:
            text = src.joinpath(f.path).read_text(encoding="utf-8")
            out[f.path] = prefixed(text, nm).encode("utf-8")
        else:
            out[f.path] = env.get_template(f.template).render(ctx).encode("utf-8")
    return out


def _previous(out: Path) -> dict[str, str]:
    """``files`` of an earlier ``FIRMWARE.json`` in ``out`` (empty when none is readable)."""
    try:
        man = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
        files = man["files"] if man.get("generator") == GENERATOR else {}
        return {str(k): str(v) for k, v in files.items()}
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return {}


def write_firmware(
    out_dir: str | Path, prefix: str = "pam", controller: str = "controller", force: bool = False
) -> dict[str, str]:
    """Write the skeleton into ``out_dir`` (module docstring: what is written, what is kept).

    Parameters
    ----------
    out_dir : str or Path
        The firmware's directory (created if missing).
    prefix : str
        C prefix of the generated controller.
    controller : str
        Where the generated controller goes, relative to ``out_dir`` (one path component).
    force : bool
        Replace skeleton files that are in the way even if pamgen did not write them as they
        are (files outside the skeleton are never touched).

    Returns
    -------
    dict
        Relative path to SHA-256 of every skeleton file (as recorded in FIRMWARE.json).

    Raises
    ------
    OutputError
        Naming ``--out`` and the rule: not a directory, files in the way, the controller
        directory colliding with the skeleton, or an operating-system error.
    """
    out = Path(out_dir)
    if not controller or Path(controller).name != controller or controller in (".", ".."):
        raise OutputError(f"--controller {controller!r}: must be one directory name")
    files = render_skeleton(prefix, controller)
    tops = {Path(p).parts[0] for p in files} | {MANIFEST}
    if controller in tops:
        raise OutputError(f"--controller {controller}: collides with the skeleton's {controller}")
    if out.exists() and not out.is_dir():
        raise OutputError(f"--out {out}: exists and is not a directory")
    before = _previous(out)
    in_way = []
    for rel, data in files.items():
        dest = out / rel
        if dest.is_symlink() or (dest.exists() and not dest.is_file()):
            in_way.append(f"{rel} (not a regular file)")
        elif dest.is_file():
            have = _sha256(dest.read_bytes())
            if have != _sha256(data) and before.get(rel) != have:
                in_way.append(rel)
    if in_way and not force:
        raise OutputError(
            f"--out {out}: holds files {GENERATOR} did not write, or edited since "
            f"({', '.join(sorted(in_way)[:10])}{', ...' if len(in_way) > 10 else ''}); "
            "refusing to overwrite them (--force replaces these files of the skeleton)"
        )
    digests = {rel: _sha256(data) for rel, data in sorted(files.items())}
    manifest = {
        "generator": GENERATOR,
        "prefix": prefix,
        "controller": controller,
        "api_version": api_version_string(),
        "files": digests,
    }
    try:
        for rel, data in files.items():
            dest = out / rel
            if not (dest.is_file() and _sha256(dest.read_bytes()) == digests[rel]):
                write_atomic(dest, data)
        write_atomic(out / MANIFEST, json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    except OSError as exc:
        raise OutputError(
            f"--out {out}: cannot write: {exc.strerror or exc} ({exc.filename})"
        ) from exc
    return digests
