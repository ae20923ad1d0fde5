"""The user's host compiler: flags, refusal of cross compilers, the SIL library build."""

from __future__ import annotations

import os
import platform
import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pamgen.codegen.cbuild import BuildError, GeneratedController, header_macro
from pamgen.codegen.cflags import STRICT_FLAGS
from pamgen.codegen.objcache import CompileError, cached_object
from pamgen.verify.report import VerifyInputError

#: flags used when neither --cflags nor $CFLAGS is given: the project's strict set
DEFAULT_CFLAGS: tuple[str, ...] = (*STRICT_FLAGS, "-O2")
#: flags that make the linker add crtfastmath.o (flush-to-zero at load time)
FAST_MATH_LINK_FLAGS = ("-ffast-math", "-Ofast", "-funsafe-math-optimizations")
#: flags that let the compiler change the arithmetic the SIL checks compare bit for bit (or
#: to the documented tolerances): reassociation, contraction, single-precision constants
VALUE_CHANGING_FLAGS = (
    "-ffast-math",
    "-Ofast",
    "-funsafe-math-optimizations",
    "-fassociative-math",
    "-freciprocal-math",
    "-ffinite-math-only",
    "-fno-signed-zeros",
    "-ffp-contract=fast",
    "-fsingle-precision-constant",
)


def value_changing_flags(cflags: tuple[str, ...] | list[str]) -> list[str]:
    """The flags of ``cflags`` that can make the C disagree with the Python reference."""
    return [f for f in cflags if f in VALUE_CHANGING_FLAGS]


#: machine names of one architecture (``uname -m`` and compiler triples differ)
_ARCH_ALIASES = {
    "amd64": "x86_64",
    "x64": "x86_64",
    "arm64": "aarch64",
    "i386": "i686",
    "i486": "i686",
    "i586": "i686",
}


@dataclass(frozen=True)
class Toolchain:
    """A host compiler and the flags of the user's build.

    Attributes
    ----------
    cc : str
        Compiler command (absolute path).
    cflags : tuple of str
        The user's flags (``-fPIC`` and the precision define are added for the SIL build).
    target : str
        ``cc -dumpmachine``.
    version : str
        First line of ``cc --version``.
    """

    cc: str
    cflags: tuple[str, ...]
    target: str
    version: str

    def describe(self) -> str:
        """One line: compiler, version, target, flags."""
        return f"{self.version} ({self.target}), flags: {' '.join(self.cflags)}"


def _arch(triple_or_machine: str) -> str:
    a = triple_or_machine.split("-")[0].lower()
    return _ARCH_ALIASES.get(a, a)


def resolve_toolchain(cc: str | None, cflags: str | None) -> Toolchain:
    """The compiler and flags of ``--cc``/``--cflags``, defaulting to ``$CC``/``$CFLAGS``.

    Parameters
    ----------
    cc : str or None
        Compiler command; None: ``$CC``, else ``cc``, else ``gcc``.
    cflags : str or None
        Flags as one shell-quoted string; None: ``$CFLAGS``, else :data:`DEFAULT_CFLAGS`.

    Returns
    -------
    Toolchain
        The resolved toolchain.

    Raises
    ------
    VerifyInputError
        No such compiler, or a cross compiler (its objects cannot load on this host).
    """
    name = cc or os.environ.get("CC") or ("cc" if shutil.which("cc") else "gcc")
    words = shlex.split(name)
    path = shutil.which(words[0]) if words else None
    if path is None:
        raise VerifyInputError(f"--cc {name!r}: no such compiler on PATH")
    flag_text = cflags if cflags is not None else os.environ.get("CFLAGS")
    flags = tuple(shlex.split(flag_text)) if flag_text else DEFAULT_CFLAGS
    res = subprocess.run([path, *words[1:], "-dumpmachine"], capture_output=True, text=True)
    target = res.stdout.strip()
    ver = subprocess.run([path, *words[1:], "--version"], capture_output=True, text=True)
    version = (ver.stdout.splitlines() or [name])[0]
    host = _arch(platform.machine())
    if res.returncode != 0 or not target:
        raise VerifyInputError(
            f"--cc {name!r}: `{name} -dumpmachine` failed; pamgen verify needs a GCC or Clang "
            "compatible host compiler"
        )
    if _arch(target) != host or any(t in target for t in ("-none-", "eabi", "elf")):
        raise VerifyInputError(
            f"--cc {name!r} is a cross compiler (target {target}, this host is {host}): its "
            "objects cannot load here for the SIL checks. Verify on the target with --pil "
            "(Cortex-M4F under QEMU) or run the exported vectors there (pamgen vectors)"
        )
    return Toolchain(path, (*words[1:], *flags), target, version)


def build_sil(
    tc: Toolchain, src: Path, build_dir: Path, precision: str, prefix: str
) -> GeneratedController:
    """Compile every ``.c`` of ``src`` with the user's compiler and flags, then bind it.

    Parameters
    ----------
    tc : Toolchain
        Compiler and flags.
    src : Path
        The generated directory.
    build_dir : Path
        Where the shared library goes.
    precision : {"double", "float"}
        ``float`` adds ``-D<PREFIX>_USE_FLOAT``.
    prefix : str
        Symbol prefix.

    Returns
    -------
    GeneratedController
        The ctypes binding.

    Raises
    ------
    BuildError
        With the compiler's diagnostics (the user's flags may not build the code).
    """
    flags = [*tc.cflags, "-fPIC"]
    if precision == "float":
        flags.append(f"-D{prefix.upper()}_USE_FLOAT")
    try:
        objects = [cached_object(tc.cc, flags, s, [src]) for s in sorted(src.glob("*.c"))]
    except CompileError as exc:
        raise BuildError(str(exc)) from None
    lib = build_dir / f"lib{prefix}_verify_{precision}.so"
    lib.parent.mkdir(parents=True, exist_ok=True)
    # the link must not add crtfastmath.o (-ffast-math, -Ofast, ...): it would set
    # flush-to-zero for this whole process, the Python reference included
    link_flags = [f for f in tc.cflags if f not in FAST_MATH_LINK_FLAGS]
    link = [tc.cc, "-shared", *link_flags, *map(str, objects), "-o", str(lib), "-lm"]
    res = subprocess.run(link, capture_output=True, text=True, check=False)
    if res.returncode != 0:
        raise BuildError(f"{' '.join(link)}\n{res.stdout}{res.stderr}")
    n_derived = header_macro(src / f"{prefix}_gains.h", f"{prefix.upper()}_N_DERIVED")
    try:
        cc = GeneratedController(lib, precision, prefix, n_derived)
    except OSError as exc:  # built, but not loadable on this host
        raise VerifyInputError(
            f"the library built by {tc.cc} cannot be loaded on this host ({exc}); for a cross "
            "compiler use --pil"
        ) from None
    except AttributeError as exc:
        raise BuildError(f"the generated library lacks a function of the C API: {exc}") from None
    if not subnormals_work():
        raise VerifyInputError(
            f"loading {lib} switched this process to flush-to-zero arithmetic (a constructor "
            "set by the flags); the SIL checks cannot run next to the Python reference"
        )
    return cc


def subnormals_work() -> bool:
    """Whether this process still computes subnormal results (no flush-to-zero mode)."""
    tiny = np.float64(2.2250738585072014e-308)  # smallest normal double
    return bool(tiny / np.float64(4.0) > 0.0)
