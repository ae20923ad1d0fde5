"""The C language level and the strict warning set every generated file must pass.

Used by the SIL builds (:mod:`pamgen.codegen.cbuild`) and printed into the generated build files
(``CMakeLists.txt``, ``<prefix>_sources.mk``), so a user's build can check exactly what the
project checks.  Flags of GCC and Clang.
"""

from __future__ import annotations

#: the C standard of the generated code
C_STANDARD = 99
#: warnings, as errors, for the float and the double build
WARNING_FLAGS: tuple[str, ...] = (
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wconversion",
    "-Wdouble-promotion",
    "-Wshadow",
    "-Werror",
)
#: the whole strict set: language level and warnings
STRICT_FLAGS: tuple[str, ...] = (f"-std=c{C_STANDARD}", *WARNING_FLAGS)

#: GCC's code generation of the generated controller (``<prefix>_controller.c``) for a
#: Cortex-M: its full redundancy elimination merges the reads that the printer places at each
#: use into values held across the step, which GCC then spills; its if-conversion turns the
#: branches around the printer's guarded blocks back into predicated instructions that run
#: either way; and with type-based alias analysis it keeps a value read from the parameters,
#: the gains or the state across the step's stores (a store to ``pam_state_t`` cannot change
#: a ``pam_gains_t``), in a register or, the step being larger than the FPU's registers, in a
#: stack slot: without it (``-fno-strict-aliasing``) each read stays where the printer put it,
#: and a load is cheaper than a spill and its reload.  Partial redundancy elimination and
#: global CSE stay on: with the kernels inlined into ``pam_ctrl_step`` (PAM_FLATTEN) they
#: merge the kernels' common work.  They change no value (CHANGELOG.md, 7.1 and 7.2, has the
#: measurements); the other generated files keep GCC's defaults (docs/embedded.md)
GCC_CONTROLLER_CODEGEN: tuple[str, ...] = (
    "-fno-tree-fre",
    "-fno-if-conversion",
    "-fno-strict-aliasing",
)
