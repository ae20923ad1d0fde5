"""On-disk cache of printed kernels (:func:`pamgen.codegen.printer.print_kernel` results).

Printing the law's kernels takes about half a second of ``pamgen generate``; the result is a
pure function of the CasADi function (its serialized instruction list, constants included),
the C bindings of its arguments, the prefix and real type, the in-place aliases, the traced
outputs, the printer's options, the printer's source (every ``codegen/printer*.py``) and the
CasADi and Python versions.  :func:`printed` keys an entry on all of them
(:func:`pamgen.model.derivation_cache.cached`): an entry is written to a temporary file and
renamed into place, an unreadable one is printed again and replaced, and a changed input of
any kind gives a new key, so a stale entry is never read.  ``PAMGEN_NO_DERIVATION_CACHE``
disables it like the derivation cache.
"""

from __future__ import annotations

import hashlib
import pickle
from collections.abc import Sequence
from pathlib import Path

import casadi as ca

from pamgen.codegen import printer
from pamgen.codegen.printer import PrintedKernel, print_kernel
from pamgen.model.derivation_cache import cached

#: sub-directory of :func:`pamgen.core.resources.cache_dir`
CACHE_SUB = "kernels"


def printer_sources() -> tuple[Path, ...]:
    """The printer's source files (``printer.py`` and every ``printer_*.py`` beside it)."""
    base = Path(printer.__file__).resolve().parent
    return tuple(sorted(base.glob("printer*.py")))


def _salt(
    fn: ca.Function,
    inputs: Sequence[Sequence[str]],
    outputs: Sequence[Sequence[str]],
    prefix: str,
    real: str,
    inplace: dict[int, int] | None,
    trace: Sequence[tuple[str, str]],
    guard_regions: bool = True,
) -> bytes:
    h = hashlib.sha256(fn.serialize().encode())
    h.update(
        repr(
            (
                [list(x) for x in inputs],
                [list(x) for x in outputs],
                prefix,
                real,
                sorted((inplace or {}).items()),
                [tuple(t) for t in trace],
                guard_regions,
            )
        ).encode()
    )
    return h.digest()


def printed(
    fn: ca.Function,
    inputs: Sequence[Sequence[str]],
    outputs: Sequence[Sequence[str]],
    prefix: str,
    real: str,
    inplace: dict[int, int] | None = None,
    trace: Sequence[tuple[str, str]] = (),
    guard_regions: bool = True,
) -> PrintedKernel:
    """:func:`pamgen.codegen.printer.print_kernel` with its default options, through the disk cache.

    Parameters
    ----------
    fn, inputs, outputs, prefix, real, inplace, trace, guard_regions
        As for :func:`pamgen.codegen.printer.print_kernel`.

    Returns
    -------
    PrintedKernel
        The statements, the same as a fresh print.

    Raises
    ------
    PrinterError
        As :func:`pamgen.codegen.printer.print_kernel` (an error is never cached).
    """
    return cached(
        f"kernel-{fn.name()}",
        printer_sources(),
        lambda: print_kernel(
            fn, inputs, outputs, prefix, real, inplace, guard_regions=guard_regions, trace=trace
        ),
        ("casadi",),
        pickle.dumps,
        pickle.loads,
        salt=_salt(fn, inputs, outputs, prefix, real, inplace, trace, guard_regions),
        sub=CACHE_SUB,
    )
